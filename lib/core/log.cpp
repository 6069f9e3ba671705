// Logging implementation: one mutex around stderr writes.
#include "core/log.h"

#include <pthread.h>

#include <atomic>
#include <cstdio>
#include <mutex>

namespace gala::log {
namespace {
std::string& program_name() {
  static std::string name = "gala";
  return name;
}
std::atomic<Level> g_level{Level::kInfo};
std::mutex g_mutex;
// a child forked while another thread writes a line must not inherit the lock held
[[maybe_unused]] const bool g_fork_safe =
    pthread_atfork([] { g_mutex.lock(); }, [] { g_mutex.unlock(); }, [] { g_mutex.unlock(); }) == 0;
}  // namespace

void set_program(std::string name) { program_name() = std::move(name); }
const std::string& program() { return program_name(); }
void set_level(Level l) { g_level.store(l); }
Level level() { return g_level.load(); }

void write(Level l, std::string_view message) {
  static constexpr const char* kNames[] = {"debug", "info", "warning", "error"};
  std::lock_guard lock(g_mutex);
  if (l == Level::kInfo) {
    std::fprintf(stderr, "%s: %.*s\n", program_name().c_str(), int(message.size()), message.data());
  } else {
    std::fprintf(stderr, "%s: %s: %.*s\n", program_name().c_str(), kNames[int(l)], int(message.size()), message.data());
  }
}

}  // namespace gala::log
