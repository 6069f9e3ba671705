// The one scratch-folder helper of the tests: a fresh, empty folder per (process, tag),
// removed with everything in it when the test process exits, whether its tests passed
// or failed (GALA_KEEP_TEST_FILES=1 keeps them for a look).
#pragma once

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

namespace gala::test_support {

namespace detail {
class ScratchRegistry {
 public:
  ~ScratchRegistry() {
    const char* keep = std::getenv("GALA_KEEP_TEST_FILES");
    if (keep && std::string(keep) == "1") return;
    std::error_code ec;
    for (const auto& d : dirs_) std::filesystem::remove_all(d, ec);
  }
  void add(const std::filesystem::path& d) {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& known : dirs_)
      if (known == d) return;
    dirs_.push_back(d);
  }

 private:
  std::mutex mu_;
  std::vector<std::filesystem::path> dirs_;
};
inline ScratchRegistry& scratch_registry() {
  static ScratchRegistry registry;
  return registry;
}
}  // namespace detail

/// <tmp>/gala_<tag>_<pid>, emptied and created now, removed at process exit.
inline std::filesystem::path scratch_dir(const std::string& tag) {
  const auto d = std::filesystem::temp_directory_path() / ("gala_" + tag + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  detail::scratch_registry().add(d);
  return d;
}

}  // namespace gala::test_support
