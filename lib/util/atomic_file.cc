#include "lib/util/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace mvg {
namespace {
std::atomic<int> temp_counter{0};
}

AtomicFile::AtomicFile(const std::string& path) : path_(path) {
  temp_path_ = path + ".tmp." + std::to_string(getpid()) + "." + std::to_string(temp_counter++);
  stream_.open(temp_path_, std::ios::out | std::ios::binary | std::ios::trunc);
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    stream_.close();
    std::remove(temp_path_.c_str());
  }
}

bool AtomicFile::Commit(std::string* error) {
  if (committed_) return true;
  if (!stream_.is_open()) {
    *error = "cannot create " + temp_path_ + ": " + std::strerror(errno);
    return false;
  }
  stream_.flush();
  const bool good = stream_.good();
  stream_.close();
  if (!good || stream_.fail()) {
    *error = "write failed: " + path_;
    return false;
  }
  if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    *error = "cannot rename " + temp_path_ + " to " + path_ + ": " + std::strerror(errno);
    return false;
  }
  committed_ = true;
  return true;
}

bool WriteFileAtomic(const std::string& path, const std::string& content, std::string* error) {
  AtomicFile file(path);
  if (!file.ok()) {
    *error = "cannot write " + path + ": " + std::strerror(errno);
    return false;
  }
  file.stream().write(content.data(), static_cast<std::streamsize>(content.size()));
  return file.Commit(error);
}

bool ReadFileToString(const std::string& path, std::string* content, std::string* error) {
  std::ifstream file(path, std::ios::in | std::ios::binary);
  if (!file) {
    *error = "cannot open " + path + ": " + std::strerror(errno);
    return false;
  }
  std::ostringstream buffer;
  buffer << file.rdbuf();
  *content = buffer.str();
  return true;
}

}  // namespace mvg
