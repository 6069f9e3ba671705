// Progress output: plain lines off a terminal, silence when quiet, rate and ETA text.
#include "core/progress.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace gala {
namespace {

std::string read_all(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string out;
  char buf[256];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) out.append(buf, n);
  return out;
}

TEST(ProgressTest, PlainModePrintsFinalLineWithCounts) {
  std::FILE* f = std::tmpfile();
  {
    Progress p("convert", 10, "episodes", {.stream = f, .force_terminal = 0, .plain_interval_s = 1e9});
    for (int i = 0; i < 10; ++i) p.add();
  }
  const std::string out = read_all(f);
  std::fclose(f);
  EXPECT_NE(out.find("convert: 10/10 episodes (100.0%)"), std::string::npos) << out;
  EXPECT_EQ(out.find('\r'), std::string::npos) << "no carriage returns off a terminal";
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1);
}

TEST(ProgressTest, QuietPrintsNothing) {
  std::FILE* f = std::tmpfile();
  {
    Progress p("convert", 3, "episodes", {.quiet = true, .stream = f});
    p.add(3);
  }
  EXPECT_EQ(read_all(f), "");
  std::fclose(f);
}

TEST(ProgressTest, TerminalModeRedrawsLine) {
  std::FILE* f = std::tmpfile();
  {
    Progress p("check", 4, "shards", {.stream = f, .force_terminal = 1, .terminal_interval_s = 0});
    p.add();
    p.add();
  }
  const std::string out = read_all(f);
  std::fclose(f);
  EXPECT_NE(out.find("\r\033[Kcheck: 1/4 shards"), std::string::npos) << out;
  EXPECT_NE(out.find("eta"), std::string::npos) << out;
}

TEST(ProgressTest, DurationFormatting) {
  EXPECT_EQ(format_duration(1.54), "1.5 s");
  EXPECT_EQ(format_duration(200), "3 min 20 s");
  EXPECT_EQ(format_duration(7500), "2 h 05 min");
}

}  // namespace
}  // namespace gala
