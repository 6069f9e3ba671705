// Runs a built gala tool as a user would (through the shell, stdout and stderr together)
// for the CLI tests of every module.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace gala::test_support {

struct ToolRun {
  int code = -1;    ///< exit status (-1 when the tool did not exit normally)
  std::string out;  ///< stdout and stderr together
};

/// Runs a shell command line and waits for it: its stdout (add "2>&1" for stderr) and exit code.
inline ToolRun run_shell(const std::string& cmd) {
  ToolRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// Runs "<build>/bin/<args>" (e.g. "gala-check -q data/") and waits for it.
inline ToolRun run_tool(const std::string& args) { return run_shell(std::string(GALA_TOOLS_DIR) + "/" + args + " 2>&1"); }

}  // namespace gala::test_support
