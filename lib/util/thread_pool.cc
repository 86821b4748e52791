#include "lib/util/thread_pool.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

namespace mvg {

int ResolveNumThreads(int num_threads) {
  if (num_threads < 0) {
    throw std::invalid_argument("thread count must be >= 0 (0 = every core), got " + std::to_string(num_threads));
  }
  if (num_threads > 0) return num_threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void ParallelFor(size_t n, int num_threads, const std::function<void(size_t)>& fn,
                 const ProgressCallback& progress) {
  const size_t num_workers = std::min<size_t>(ResolveNumThreads(num_threads), n);
  if (num_workers <= 1) {
    for (size_t i = 0; i < n; ++i) {
      fn(i);
      if (progress) progress(i + 1);
    }
    if (progress && n == 0) progress(0);
    return;
  }

  std::atomic<size_t> next{0};
  std::atomic<bool> failed{false};
  std::mutex mutex;
  std::condition_variable changed;
  size_t done = 0, running = 0;
  std::exception_ptr first_error;
  auto work = [&] {
    for (size_t i = next++; i < n && !failed; i = next++) {
      std::exception_ptr error;
      try {
        fn(i);
      } catch (...) {
        error = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(mutex);
      if (error) {
        if (!first_error) first_error = error;
        failed = true;
      } else {
        ++done;
      }
      changed.notify_one();
    }
    std::lock_guard<std::mutex> lock(mutex);
    --running;
    changed.notify_one();
  };

  // Threads are joined before this function returns, also when starting one
  // fails part-way (std::system_error): the loop then runs on fewer threads.
  std::vector<std::thread> threads;
  threads.reserve(num_workers);
  for (size_t t = 0; t < num_workers; ++t) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++running;
    }
    try {
      threads.emplace_back(work);
    } catch (const std::system_error&) {
      std::lock_guard<std::mutex> lock(mutex);
      --running;
      break;
    }
  }
  if (threads.empty()) {
    ++running;
    work();  // No thread could be started: the calling thread does it all.
  }

  size_t reported = static_cast<size_t>(-1);
  std::unique_lock<std::mutex> lock(mutex);
  while (true) {
    const size_t now = done;
    const bool finished = running == 0;
    if (now != reported && progress && !first_error) {
      lock.unlock();
      progress(now);
      lock.lock();
      reported = now;
      continue;
    }
    if (finished) break;
    changed.wait(lock);
  }
  lock.unlock();
  for (std::thread& thread : threads) thread.join();
  if (first_error) std::rethrow_exception(first_error);
}

}  // namespace mvg
