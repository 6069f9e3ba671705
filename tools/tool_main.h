// Shared top of every gala tool's main: program name for messages, exit codes (0 ok,
// 1 failure or findings, 2 usage) and the house style for errors.
#pragma once

#include <CLI/CLI.hpp>
#include <malloc.h>

#include <cstdio>
#include <exception>
#include <functional>
#include <string>

#include "core/log.h"
#include "core/status.h"

namespace gala::tools {

/// Parses with CLI11 and runs `body`; maps parse errors to exit 2, StatusError and other
/// exceptions to "<tool>: error: ..." and exit 1 (2 for usage errors).
/// Keeps the tools' large, short-lived buffers (an episode's clouds are megabytes,
/// allocated and freed once per episode) in the heap instead of a fresh mmap each time:
/// glibc would otherwise map, fault in and unmap them again for every episode (measured:
/// 5.5× the page faults and a quarter of a DROID conversion's time). Freed memory up to
/// 256 MiB stays with the process.
inline void keep_large_buffers_in_the_heap() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
}

inline int run_tool(CLI::App& app, int argc, char** argv, const std::function<int()>& body) {
  log::set_program(app.get_name());
  keep_large_buffers_in_the_heap();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string what = e.what();
    if (!what.empty()) what[0] = char(std::tolower(static_cast<unsigned char>(what[0])));
    while (!what.empty() && (what.back() == '.' || what.back() == '\n')) what.pop_back();
    std::fprintf(stderr, "%s: error: %s\nrun '%s --help' for usage\n", app.get_name().c_str(), what.c_str(),
                 app.get_name().c_str());
    return 2;
  }
  try {
    return body();
  } catch (const StatusError& e) {
    log::error("{}", e.status().to_string());
    return exit_code(e.status());
  } catch (const std::exception& e) {
    log::error("{}", e.what());
    return 1;
  }
}

/// Prints a failed status in the house style and returns its exit code.
inline int report(const Status& s) {
  if (s.is_ok()) return 0;
  log::error("{}", s.to_string());
  return exit_code(s);
}

}  // namespace gala::tools
