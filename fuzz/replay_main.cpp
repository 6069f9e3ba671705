// The short fuzz pass of the ordinary test suite (any compiler): writes the harness's
// seeds, runs each seed, every file of the regression folders given, then a fixed number
// of seeded random mutations of the seeds (bit flips, byte changes, truncations, splices):
// the same inputs on every machine, so a pass or a failure is reproducible.
//
//   fuzz_replay_<harness> [--mutations N] [--seed S] [--seconds T] [REGRESSION_DIR ...]
//
// --seconds only caps a slow machine (the run then stops early, saying so).
#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "fuzz_util.h"

namespace fs = std::filesystem;

namespace {

// the input being run, written out by the crash handlers below as ./fuzz-crash-input
std::string g_current;

void save_current_input() {
  const int fd = ::open("fuzz-crash-input", O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return;
  ssize_t unused = ::write(fd, g_current.data(), g_current.size());
  (void)unused;
  ::close(fd);
  static const char msg[] = "fuzz replay: the failing input is in ./fuzz-crash-input\n";
  unused = ::write(2, msg, sizeof(msg) - 1);
}

void on_signal(int sig) {
  save_current_input();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::string mutate(const std::vector<std::string>& seeds, std::mt19937_64& rng) {
  std::string s = seeds[rng() % seeds.size()];
  const int edits = 1 + int(rng() % 8);
  for (int k = 0; k < edits && !s.empty(); ++k) {
    const size_t at = rng() % s.size();
    switch (rng() % 6) {
      case 0:
        s[at] = char(s[at] ^ (1u << (rng() % 8)));
        break;  // bit flip
      case 1:
        s[at] = char(rng());
        break;  // random byte
      case 2:
        s.resize(at);
        break;  // truncation
      case 3:
        s.insert(at, 1 + rng() % 16, char(rng()));
        break;  // insertion
      case 4:
        s[at] = char("\0\xff\x7f\x80 0-9.eE,\n"[rng() % 14]);
        break;    // interesting byte
      default: {  // splice another seed
        const std::string& o = seeds[rng() % seeds.size()];
        if (!o.empty()) s.replace(at, std::min(s.size() - at, size_t(1 + rng() % 64)), o.substr(rng() % o.size(), 64));
      }
    }
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  double seconds = 120;
  long mutations = 2000;
  uint64_t seed = 1;
  std::vector<fs::path> regression_dirs;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--seconds") && i + 1 < argc)
      seconds = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--seed") && i + 1 < argc)
      seed = std::strtoull(argv[++i], nullptr, 10);
    else if (!std::strcmp(argv[i], "--mutations") && i + 1 < argc)
      mutations = std::atol(argv[++i]);
    else
      regression_dirs.emplace_back(argv[i]);
  }
  std::set_terminate([] {
    try {
      if (auto e = std::current_exception()) std::rethrow_exception(e);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fuzz replay: uncaught exception: %s\n", e.what());
    } catch (...) {
    }
    save_current_input();
    std::abort();
  });
  for (int sig : {SIGSEGV, SIGABRT, SIGFPE, SIGBUS}) std::signal(sig, on_signal);
  gala::fuzz::init();
  const fs::path seed_dir = gala::fuzz::scratch() / "seeds";
  gala::fuzz::write_seeds(seed_dir);
  std::vector<std::string> seeds;
  for (const auto& e : fs::directory_iterator(seed_dir)) seeds.push_back(read_all(e.path()));
  if (seeds.empty()) {
    std::fprintf(stderr, "no seeds written\n");
    return 1;
  }
  auto run = [](const std::string& s) {
    g_current = s;
    gala::fuzz::run_one(reinterpret_cast<const uint8_t*>(g_current.data()), g_current.size());
  };
  for (const auto& s : seeds) run(s);
  int regressions = 0;
  for (const auto& d : regression_dirs) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(d, ec)) {
      run(read_all(e.path()));
      ++regressions;
    }
  }
  std::mt19937_64 rng(seed);
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  long mutated = 0;
  for (; mutated < mutations; ++mutated) {
    if (std::chrono::steady_clock::now() > end) {
      std::printf("time cap of %.0f s reached\n", seconds);
      break;
    }
    run(mutate(seeds, rng));
  }
  std::printf("%zu seeds, %d regression inputs, %ld mutations: no crash\n", seeds.size(), regressions, mutated);
  return 0;
}
