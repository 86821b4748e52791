// Atomic output: data goes to a temporary file beside the target and is
// renamed into place only once complete, so an existing output is never left
// half-written and a failed run leaves nothing behind.
#pragma once

#include <fstream>
#include <string>

namespace mvg {

class AtomicFile {
 public:
  // Opens PATH.tmp.<pid>.<n> for writing (binary mode).
  explicit AtomicFile(const std::string& path);
  ~AtomicFile();  // Removes the temporary file unless committed.
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  bool ok() const { return stream_.good(); }
  std::ostream& stream() { return stream_; }
  const std::string& path() const { return path_; }
  // Flushes, closes and renames into place. False (with the reason) if any
  // write failed; the target is then untouched.
  bool Commit(std::string* error);

 private:
  std::string path_;
  std::string temp_path_;
  std::ofstream stream_;
  bool committed_ = false;
};

// Writes `content` to `path` atomically.
bool WriteFileAtomic(const std::string& path, const std::string& content, std::string* error);

// Reads a whole file; false (with the reason) if it cannot be opened.
bool ReadFileToString(const std::string& path, std::string* content, std::string* error);

}  // namespace mvg
