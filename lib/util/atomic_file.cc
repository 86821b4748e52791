#include "lib/util/atomic_file.h"

#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>

namespace mvg {
namespace {

std::atomic<int> temp_counter{0};

// The interrupt registry: fixed storage, so the signal handler reads it
// without allocating. A slot is kFree, kClaimed (its path being copied in),
// kWatched (a folder holding temporary files: the handler removes every
// entry named *.tmp.<pid>.* in it, however many there are) or kTree (a
// temporary folder, removed with everything in it).
enum SlotState : int { kFree = 0, kClaimed = 1, kWatched = 2, kTree = 3 };
constexpr int kNumSlots = 256;
struct Slot {
  std::atomic<int> state{kFree};
  char path[PATH_MAX];
};
Slot g_slots[kNumSlots];
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs lock-free atomics");
std::mutex g_watch_mutex;  // serializes WatchFolder's look-up-then-claim (never taken by the handler)

std::atomic<int> g_holding{0};          // > 0 while renames run with interrupts held
std::atomic<int> g_pending_signal{0};   // the signal that arrived meanwhile
std::atomic<bool> g_installed{false};

struct Dirent64 {
  uint64_t d_ino;
  int64_t d_off;
  unsigned short d_reclen;
  unsigned char d_type;
  char d_name[];
};

bool IsDotOrDotDot(const char* name) { return name[0] == '.' && (name[1] == 0 || (name[1] == '.' && name[2] == 0)); }

// Calls visit(name) for every entry of the open folder `fd` but . and ..,
// then closes it; getdents64 into a stack buffer, so async-signal-safe.
template <typename Visit>
void ForEachEntrySignalSafe(int fd, Visit&& visit) {
  alignas(8) char buffer[4096];
  for (;;) {
    const long n = syscall(SYS_getdents64, fd, buffer, sizeof(buffer));
    if (n <= 0) break;
    for (long at = 0; at < n;) {
      const Dirent64* entry = reinterpret_cast<const Dirent64*>(buffer + at);
      at += entry->d_reclen;
      if (!IsDotOrDotDot(entry->d_name)) visit(entry->d_name);
    }
  }
  close(fd);
}

// Removes everything below the open folder `fd` (then closes it) with
// async-signal-safe system calls only: getdents64, unlinkat, openat.
void RemoveContentsSignalSafe(int fd, int depth) {
  ForEachEntrySignalSafe(fd, [&](const char* name) {
    if (unlinkat(fd, name, 0) == 0) return;
    if (depth < 16) {
      const int child = openat(fd, name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      if (child >= 0) RemoveContentsSignalSafe(child, depth + 1);
    }
    unlinkat(fd, name, AT_REMOVEDIR);
  });
}

// ".tmp.<pid>." of this process, formatted without the C library.
void TempMarker(char* marker) {
  char digits[24];
  int n = 0;
  for (long pid = getpid(); pid > 0 && n < 20; pid /= 10) digits[n++] = static_cast<char>('0' + pid % 10);
  char* p = marker;
  for (const char* c = ".tmp."; *c; ++c) *p++ = *c;
  while (n > 0) *p++ = digits[--n];
  *p++ = '.';
  *p = 0;
}

bool Contains(const char* text, const char* part) {
  for (; *text; ++text) {
    const char* a = text;
    const char* b = part;
    while (*a && *b && *a == *b) ++a, ++b;
    if (!*b) return true;
  }
  return false;
}

// Unlinks this process's temporary files in the watched folder `path`.
void RemoveTempFilesSignalSafe(const char* path, const char* marker) {
  const int fd = open(path, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  ForEachEntrySignalSafe(fd, [&](const char* name) {
    if (Contains(name, marker)) unlinkat(fd, name, 0);
  });
}

void RemoveRegisteredSignalSafe() {
  char marker[40];
  TempMarker(marker);
  for (Slot& slot : g_slots) {
    const int state = slot.state.load(std::memory_order_acquire);
    if (state == kWatched) {
      RemoveTempFilesSignalSafe(slot.path, marker);
    } else if (state == kTree) {
      const int fd = open(slot.path, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      if (fd >= 0) RemoveContentsSignalSafe(fd, 0);
      rmdir(slot.path);
    }
  }
}

void HandleInterrupt(int signal_number) {
  if (g_holding.load() > 0) {
    g_pending_signal.store(signal_number);
    return;
  }
  RemoveRegisteredSignalSafe();
  _exit(128 + signal_number);
}

int ClaimSlot(const std::string& path, SlotState state) {
  if (path.size() >= PATH_MAX) return -1;
  for (int i = 0; i < kNumSlots; ++i) {
    int expected = kFree;
    if (g_slots[i].state.compare_exchange_strong(expected, kClaimed)) {
      std::memcpy(g_slots[i].path, path.c_str(), path.size() + 1);
      g_slots[i].state.store(state, std::memory_order_release);
      return i;
    }
  }
  return -1;
}

// The folder of `file_path` is watched for this process's temporary files
// (once; folders stay watched for the life of the process).
void WatchFolderOf(const std::string& file_path) {
  const size_t slash = file_path.find_last_of('/');
  const std::string folder = slash == std::string::npos ? "." : slash == 0 ? "/" : file_path.substr(0, slash);
  std::lock_guard<std::mutex> lock(g_watch_mutex);
  for (const Slot& slot : g_slots) {
    if (slot.state.load(std::memory_order_acquire) == kWatched && folder == slot.path) return;
  }
  ClaimSlot(folder, kWatched);
}

std::string TempPathFor(const std::string& path) {
  return path + ".tmp." + std::to_string(getpid()) + "." + std::to_string(temp_counter++);
}

// The one transaction alive, if any.
std::atomic<OutputTransaction*> g_transaction{nullptr};

}  // namespace

void InstallInterruptCleanup() {
  if (g_installed.exchange(true)) return;
  struct sigaction action;
  std::memset(&action, 0, sizeof(action));
  action.sa_handler = HandleInterrupt;
  sigfillset(&action.sa_mask);  // one handler at a time
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int RegisterTempFolder(const std::string& path) { return ClaimSlot(path, kTree); }

void UnregisterTempFolder(int slot) {
  if (slot >= 0 && slot < kNumSlots) g_slots[slot].state.store(kFree, std::memory_order_release);
}

void WithInterruptsHeld(const std::function<void()>& renames) {
  ++g_holding;
  renames();
  if (--g_holding == 0) {
    const int pending = g_pending_signal.exchange(0);
    if (pending != 0) HandleInterrupt(pending);
  }
}

AtomicFile::AtomicFile(const std::string& path) : path_(path), temp_path_(TempPathFor(path)) {
  WatchFolderOf(temp_path_);  // before the file exists, so no moment leaks it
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
  if (OutputTransaction* transaction = g_transaction.load()) {
    transaction->Add(temp_path_, path_);
    committed_ = true;
    return true;
  }
  bool renamed = false;
  WithInterruptsHeld([&] { renamed = std::rename(temp_path_.c_str(), path_.c_str()) == 0; });
  if (!renamed) {
    *error = "cannot rename " + temp_path_ + " to " + path_ + ": " + std::strerror(errno);
    return false;
  }
  committed_ = true;
  return true;
}

OutputTransaction::OutputTransaction() {
  OutputTransaction* expected = nullptr;
  if (!g_transaction.compare_exchange_strong(expected, this)) {
    throw std::logic_error("OutputTransaction: another transaction is already open");
  }
}

OutputTransaction::~OutputTransaction() {
  g_transaction.store(nullptr);
  if (done_) return;
  for (const Staged& staged : staged_) std::remove(staged.temp_path.c_str());
}

namespace {
// The same file for two spellings of a path ("a/x", "./a/../a/x").
std::string CanonicalPath(const std::string& path) {
  std::error_code error;
  const std::filesystem::path canonical = std::filesystem::weakly_canonical(path, error);
  return error ? path : canonical.string();
}
}  // namespace

void OutputTransaction::Add(std::string temp_path, std::string path) {
  std::lock_guard<std::mutex> lock(mutex_);
  // One run writing one file twice is two outputs given the same path
  // (mvg-eval --json X --csv X): the second would silently replace the first.
  if (!staged_canonical_.insert(CanonicalPath(path)).second && conflict_.empty()) {
    conflict_ = "two outputs of this run are the same file: " + path + " (give each output its own path)";
  }
  staged_index_[path] = staged_.size();
  staged_.push_back({std::move(temp_path), std::move(path)});
}

void OutputTransaction::AddInput(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return;
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Input& input : inputs_) {
    if (input.device == st.st_dev && input.inode == st.st_ino) return;
  }
  inputs_.push_back({static_cast<unsigned long long>(st.st_dev), static_cast<unsigned long long>(st.st_ino), path});
}

void NoteInputFile(const std::string& path) {
  if (OutputTransaction* transaction = g_transaction.load()) transaction->AddInput(path);
}

std::string OutputTransaction::Conflict() {
  std::lock_guard<std::mutex> lock(mutex_);
  return ConflictLocked();
}

std::string OutputTransaction::ConflictLocked() {
  if (!conflict_.empty()) return conflict_;
  // An output replacing a file this run read: the same device and inode
  // (whatever the spelling, links included).
  for (const Staged& staged : staged_) {
    struct stat st;
    if (stat(staged.path.c_str(), &st) != 0) continue;
    for (const Input& input : inputs_) {
      if (input.device == static_cast<unsigned long long>(st.st_dev) &&
          input.inode == static_cast<unsigned long long>(st.st_ino)) {
        return "the output " + staged.path + " is an input of this run (" + input.path +
               "): it would be replaced (give the output another path)";
      }
    }
  }
  return "";
}

OutputTransaction* OutputTransaction::Current() { return g_transaction.load(); }

std::string OutputTransaction::PathToRead(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = staged_index_.find(path);
  return it == staged_index_.end() ? path : staged_[it->second].temp_path;
}

std::string PathToRead(const std::string& path) {
  OutputTransaction* transaction = g_transaction.load();
  return transaction ? transaction->PathToRead(path) : path;
}

void RemoveOutputOnCommit(const std::string& path) {
  if (OutputTransaction* transaction = g_transaction.load()) {
    transaction->RemoveOnCommit(path);
  } else {
    std::remove(path.c_str());
  }
}

void OutputTransaction::RemoveOnCommit(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  remove_.push_back(path);
}

bool OutputTransaction::Commit(std::string* error, AfterCommit after) {
  std::lock_guard<std::mutex> lock(mutex_);
  g_transaction.store(nullptr);
  const std::string conflict = ConflictLocked();
  if (!conflict.empty()) {
    *error = conflict;
    return false;  // the destructor removes the temporary files
  }
  bool ok = true;
  WithInterruptsHeld([&] {
    for (const std::string& path : remove_) std::remove(path.c_str());
    for (const Staged& staged : staged_) {
      if (ok && std::rename(staged.temp_path.c_str(), staged.path.c_str()) != 0) {
        *error = "cannot rename " + staged.temp_path + " to " + staged.path + ": " + std::strerror(errno);
        ok = false;
      }
      if (!ok) std::remove(staged.temp_path.c_str());
    }
    if (ok && after == AfterCommit::kHoldInterruptsUntilExit) {
      // The outputs are all new, so the run is complete: one more hold that
      // is never released, so a signal that came during the renames, or
      // comes later, is never handled, and an exit of 128 + signal always
      // means that nothing changed.
      ++g_holding;
    }
  });
  done_ = true;
  return ok;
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
  NoteInputFile(path);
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
