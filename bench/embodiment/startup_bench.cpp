// Start-up cost of a job: the stages of loading each shipped embodiment in-process
// (spec, model with and without mesh repair, the whole load with the start-up cache off,
// cold and warm), and whole `gala-convert` processes: the bare process (--help), and a
// 1-episode, 10-frame DROID conversion with the cache off, cold (empty cache folder)
// and warm (the entry written by an earlier job). `robotiq_heavy` is robotiq_2f85 with
// a dense base mesh (327,680 triangles), what vendor meshes cost. Real time per run;
// the process benchmarks report the median of 9 runs.
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "../../tests/support/temp_dir.h"
#include "../io/droid_raw.h"
#include "embodiment/embodiment.h"

extern char** environ;

namespace gala::embodiment {
namespace {

namespace fs = std::filesystem;
constexpr int kSteps = 10;

// a scratch folder of this process, removed when the benchmark exits
const fs::path& bench_dir() {
  static const fs::path d = test_support::scratch_dir("startup_bench");
  return d;
}

/// robotiq_2f85 with its base mesh replaced by a dense one (an icosphere of
/// kHeavySubdivisions levels: 20·4^k triangles), a stand-in for vendor meshes.
constexpr int kHeavySubdivisions = 7;
void write_heavy_robotiq(const fs::path& d) {
  fs::create_directories(d);
  fs::copy(fs::path(GALA_SOURCE_DIR) / "embodiments" / "robotiq_2f85", d,
           fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  const geometry::TriangleMesh m = geometry::TriangleMesh::sphere(0.04, kHeavySubdivisions);
  std::string obj;
  for (int v = 0; v < m.num_vertices(); ++v)
    obj += fmt::format("v {} {} {}\n", m.vertices(v, 0), m.vertices(v, 1), m.vertices(v, 2) + 0.04);
  for (int f = 0; f < m.num_faces(); ++f)
    obj += fmt::format("f {} {} {}\n", m.faces(f, 0) + 1, m.faces(f, 1) + 1, m.faces(f, 2) + 1);
  std::ofstream(d / "meshes" / "base.obj") << obj;
}

const fs::path& heavy_robotiq() {
  static const fs::path dir = [] {
    write_heavy_robotiq(bench_dir() / "robotiq_heavy");
    return bench_dir() / "robotiq_heavy";
  }();
  return dir;
}

fs::path embodiment_dir(const std::string& name) {
  if (name == "robotiq_heavy") return heavy_robotiq();
  return fs::path(GALA_SOURCE_DIR) / "embodiments" / name;
}

// a fresh, empty cache folder
std::string fresh_cache(const std::string& tag) {
  static int n = 0;
  const fs::path d = bench_dir() / ("cache_" + tag + "_" + std::to_string(n++));
  fs::create_directories(d);
  return d.string();
}

void set_cache(const std::string& value) { ::setenv("GALA_CACHE_DIR", value.c_str(), 1); }

void BM_Spec(benchmark::State& state, const std::string& name) {
  for (auto _ : state) benchmark::DoNotOptimize(load_spec(embodiment_dir(name)).is_ok());
}

void BM_Model(benchmark::State& state, const std::string& name) {
  const EmbodimentSpec spec = value_or_throw(load_spec(embodiment_dir(name)));
  ModelOptions mo;
  mo.geometry = spec.geometry;
  mo.mesh_search_path = spec.mesh_search_path;
  mo.repair_meshes = state.range(0) != 0;
  for (auto _ : state) benchmark::DoNotOptimize(load_model(spec.model_path, spec.model_format, mo).is_ok());
}

// the whole Embodiment::load; range(0): 0 cache off, 1 cold (empty folder), 2 warm;
// range(1): --cull-buried
void BM_Load(benchmark::State& state, const std::string& name) {
  LoadOptions o;
  o.cloud.cull_buried = state.range(1) != 0;
  const int mode = int(state.range(0));
  set_cache(mode == 0 ? "off" : fresh_cache(name));
  if (mode == 2) value_or_throw(Embodiment::load(embodiment_dir(name), o));
  for (auto _ : state) {
    if (mode == 1) {
      state.PauseTiming();
      set_cache(fresh_cache(name));
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(value_or_throw(Embodiment::load(embodiment_dir(name), o)).get());
  }
  ::unsetenv("GALA_CACHE_DIR");
}

const fs::path& droid_episode() {
  static const fs::path dir = [] {
    io::bench::write_droid_raw_episode(bench_dir() / "droid" / "ep", kSteps, 0, "bench");
    return bench_dir() / "droid" / "ep";
  }();
  return dir;
}

// runs gala-convert with `args` and GALA_CACHE_DIR = `cache`, output to /dev/null
void run_convert(const std::vector<std::string>& args, const std::string& cache) {
  std::vector<std::string> env_text;
  for (char** e = environ; *e; ++e)
    if (std::string(*e).rfind("GALA_CACHE_DIR=", 0) != 0) env_text.emplace_back(*e);
  env_text.push_back("GALA_CACHE_DIR=" + cache);
  std::vector<char*> env, argv;
  for (auto& e : env_text) env.push_back(e.data());
  env.push_back(nullptr);
  const std::string exe = std::string(GALA_TOOLS_DIR) + "/gala-convert";
  std::vector<std::string> all = {exe};
  all.insert(all.end(), args.begin(), args.end());
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  if (posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), env.data()) != 0)
    throw std::runtime_error("cannot run " + exe);
  posix_spawn_file_actions_destroy(&fa);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error("gala-convert failed: " + all[1]);
}

void BM_ProcessBare(benchmark::State& state) {
  for (auto _ : state) run_convert({"--help"}, "off");
}

// range(0): 0 cache off, 1 cold (empty cache folder), 2 warm
void BM_ProcessDroid(benchmark::State& state, const std::string& name) {
  const int mode = int(state.range(0));
  const std::string out = (bench_dir() / ("out_" + name)).string();
  auto args = [&] {
    std::error_code ec;
    fs::remove_all(out, ec);
    return std::vector<std::string>{
        "droid", "-q", "-j", "1", "-e", embodiment_dir(name).string(), "-o", out, droid_episode().string()};
  };
  std::string cache = mode == 0 ? "off" : fresh_cache("droid");
  if (mode == 2) run_convert(args(), cache);
  for (auto _ : state) {
    state.PauseTiming();
    auto a = args();
    if (mode == 1) cache = fresh_cache("droid");
    state.ResumeTiming();
    run_convert(a, cache);
  }
}

void register_all() {
  for (const char* name : {"robotiq_2f85", "xhand_right", "xhand_right_mjcf", "fourier_hand_right", "robotiq_heavy"}) {
    const std::string n = name;
    benchmark::RegisterBenchmark(("BM_Spec/" + n).c_str(), BM_Spec, n)->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_Model/" + n).c_str(), BM_Model, n)
        ->ArgName("repair")
        ->Arg(0)
        ->Arg(1)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(("BM_Load/" + n).c_str(), BM_Load, n)
        ->ArgNames({"cache", "cull"})
        ->ArgsProduct({{0, 1, 2}, {0, 1}})
        ->Unit(benchmark::kMillisecond);
  }
  benchmark::RegisterBenchmark("BM_ProcessBare", BM_ProcessBare)
      ->Repetitions(9)
      ->ReportAggregatesOnly(true)
      ->Iterations(1)
      ->UseRealTime()
      ->Unit(benchmark::kMillisecond);
  for (const char* name : {"robotiq_2f85", "robotiq_heavy"})
    benchmark::RegisterBenchmark((std::string("BM_ProcessDroid/") + name).c_str(), BM_ProcessDroid, name)
        ->ArgName("cache")
        ->Arg(0)
        ->Arg(1)
        ->Arg(2)
        ->Repetitions(9)
        ->ReportAggregatesOnly(true)
        ->Iterations(1)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
}

}  // namespace
}  // namespace gala::embodiment

// `startup_bench --write-droid DIR` only writes the 10-frame episode folder and
// `--write-heavy DIR` the dense-mesh robotiq spec (for bench/embodiment/startup.sh);
// otherwise the benchmarks run.
int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--write-droid") {
    gala::io::bench::write_droid_raw_episode(argv[2], 10, 0, "bench");
    return 0;
  }
  if (argc == 3 && std::string(argv[1]) == "--write-heavy") {
    gala::embodiment::write_heavy_robotiq(argv[2]);
    return 0;
  }
  gala::embodiment::register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
