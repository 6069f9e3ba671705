// Progress for long runs: on a terminal a redrawn line with rate and ETA, otherwise
// a plain line every few seconds, nothing at all when quiet.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>

namespace gala {

struct ProgressOptions {
  bool quiet = false;                ///< print nothing
  std::FILE* stream = stderr;        ///< where to print
  int force_terminal = -1;           ///< -1 detect with isatty, 0 plain lines, 1 redrawn line
  double plain_interval_s = 10.0;    ///< seconds between plain lines
  double terminal_interval_s = 0.2;  ///< seconds between redraws
};

/// Counts finished units (episodes, frames, bytes) towards a known total; thread-safe.
class Progress {
 public:
  Progress(std::string label, int64_t total, std::string unit = "items", ProgressOptions options = {});
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// Adds `n` finished units and prints when the interval has passed.
  void add(int64_t n = 1);
  /// Prints the final line (once); called by the destructor if not before.
  void finish();

  int64_t done() const { return done_.load(); }
  /// "label: 40/100 items (40.0%), 12.5 items/s, eta 4.8 s" for the current state.
  std::string line() const;

 private:
  void print(bool final);

  std::string label_;
  std::string unit_;
  int64_t total_;
  ProgressOptions options_;
  bool terminal_;
  std::atomic<int64_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
  std::mutex mutex_;
  bool finished_ = false;
};

/// "1.5 s", "3 min 20 s", "2 h 05 min".
std::string format_duration(double seconds);

}  // namespace gala
