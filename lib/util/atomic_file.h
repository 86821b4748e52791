// Atomic output: data goes to a temporary file beside the target and is
// renamed into place only once complete, so an existing output is never left
// half-written and a failed run leaves nothing behind.
//
// Interrupts: the folders that hold temporary files are in a fixed registry;
// a SIGINT/SIGTERM handler (InstallInterruptCleanup, called by every tool's
// RunTool) removes this process's temporary files from them with
// async-signal-safe calls before exiting 128 + signal (130, 143). A signal
// that arrives while outputs are being renamed into place is held until the
// renames are done, so a group of outputs committed together
// (OutputTransaction) is either all old or all new; once a tool's transaction
// has committed (RunTool: AfterCommit::kHoldInterruptsUntilExit), the run is
// complete and signals are held until the process exits, so a tool's exit
// 130 or 143 always means that no output changed.
#pragma once

#include <fstream>
#include <functional>
#include <mutex>
#include <string>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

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
  // The temporary file, for writers that cannot use stream() (SQLite writes
  // the database file itself); they must have closed it before Commit().
  const std::string& temp_path() const { return temp_path_; }
  // Flushes, closes and renames into place (or, inside an OutputTransaction,
  // hands the complete temporary file to it). False (with the reason) if any
  // write failed; the target is then untouched.
  bool Commit(std::string* error);

 private:
  std::string path_;
  std::string temp_path_;
  std::ofstream stream_;
  bool committed_ = false;
};

// While an OutputTransaction is alive, AtomicFile::Commit (and so every
// writer in lib/) only completes its temporary file; Commit() then renames
// them all into place with interrupts held and removes the paths given to
// RemoveOnCommit (stale outputs of an earlier run). Destroyed without
// Commit(), it deletes the temporary files: nothing of the run is left.
// One transaction at a time; AtomicFile commits from worker threads are safe.
class OutputTransaction {
 public:
  OutputTransaction();
  ~OutputTransaction();
  OutputTransaction(const OutputTransaction&) = delete;
  OutputTransaction& operator=(const OutputTransaction&) = delete;

  // The transaction alive, or null.
  static OutputTransaction* Current();
  void RemoveOnCommit(const std::string& path);
  // What a signal that arrives during or after the renames does.
  enum class AfterCommit {
    kDeliverInterrupts,        // held only during the renames, then handled
    kHoldInterruptsUntilExit,  // on success, dropped: the run is complete (RunTool)
  };
  bool Commit(std::string* error, AfterCommit after = AfterCommit::kDeliverInterrupts);
  // Where a file written in this transaction can be read back before the
  // commit: its temporary file if staged here, else `path` itself.
  std::string PathToRead(const std::string& path);

  // Called by AtomicFile::Commit: the complete temporary file, renamed onto
  // `path` by Commit().
  void Add(std::string temp_path, std::string path);
  // Called by NoteInputFile: a file this run read.
  void AddInput(const std::string& path);
  // Empty, or why Commit() must not run (#16): an output would replace a file
  // this run read (an output flag given an input's path), or two outputs are
  // the same file. Commit() checks it too; RunTool asks first so that it can
  // report a usage error (exit 2).
  std::string Conflict();

 private:
  struct Staged {
    std::string temp_path, path;
  };
  struct Input {
    unsigned long long device, inode;
    std::string path;
  };
  std::string ConflictLocked();
  std::mutex mutex_;
  std::vector<Staged> staged_;
  std::unordered_map<std::string, size_t> staged_index_;
  std::unordered_set<std::string> staged_canonical_;
  std::vector<std::string> remove_;
  std::vector<Input> inputs_;
  std::string conflict_;  // two outputs on one file, found by Add
  bool done_ = false;
};

// Notes that the running tool read `path` (the readers of lib/ call it: the
// TextReader and ReadFileToString of lib/util, the features, image-header and
// database readers of lib/io), so that the open OutputTransaction refuses to
// replace it with an output. Without a transaction it does nothing.
void NoteInputFile(const std::string& path);

// SIGINT and SIGTERM remove this process's temporary files (PATH.tmp.PID.N
// of every AtomicFile, in the folders they were created in) and every
// registered temporary folder, then exit with 128 + the signal. Idempotent.
void InstallInterruptCleanup();
// Registers a temporary folder, removed with everything in it on interrupt;
// returns its slot (-1 if the registry of 256 is full or the path too long:
// the folder is then not cleaned up on interrupt).
int RegisterTempFolder(const std::string& path);
void UnregisterTempFolder(int slot);
// Runs `renames` with SIGINT/SIGTERM held: a signal arriving meanwhile takes
// effect (cleanup, exit) right after.
void WithInterruptsHeld(const std::function<void()>& renames);

// Removes `path` (a stale output of an earlier run) when the current
// OutputTransaction commits, or now if there is none.
void RemoveOutputOnCommit(const std::string& path);

// OutputTransaction::Current()->PathToRead(path), or `path` without one.
std::string PathToRead(const std::string& path);

// Writes `content` to `path` atomically.
bool WriteFileAtomic(const std::string& path, const std::string& content, std::string* error);

// Reads a whole file; false (with the reason) if it cannot be opened.
bool ReadFileToString(const std::string& path, std::string* content, std::string* error);

}  // namespace mvg
