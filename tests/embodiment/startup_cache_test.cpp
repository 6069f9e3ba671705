// The start-up cache: an embodiment from its entry poses bit-identical clouds to one
// built from its files (every shipped spec, a URDF and an MJCF written here); an edit to
// the spec, the model, a mesh or an included file misses; damaged entries are rejected
// and rebuilt; concurrent threads and processes leave a valid entry; the cache turns off.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>

#include <fmt/format.h>

#include "core/file.h"
#include "core/rng.h"
#include "embodiment/embodiment.h"
#include "embodiment/startup_cache.h"
#include "temp_dir.h"
#include "tool_run.h"

namespace gala::embodiment {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path shipped_dir() { return fs::path(GALA_SOURCE_DIR) / "embodiments"; }

void write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p, std::ios::binary) << text;
}

std::string read(const fs::path& p) { return value_or_throw(read_file(p.string())); }

// a box of half-sizes `h` centred at `c` as OBJ text; `degenerate` adds a zero-area face
std::string box_obj(Eigen::Vector3d h, Eigen::Vector3d c, bool degenerate = false) {
  static const int kFaces[12][3] = {{0, 2, 1}, {0, 3, 2}, {4, 5, 6}, {4, 6, 7}, {0, 1, 5}, {0, 5, 4},
                                    {1, 2, 6}, {1, 6, 5}, {2, 3, 7}, {2, 7, 6}, {3, 0, 4}, {3, 4, 7}};
  std::string s;
  for (int v = 0; v < 8; ++v) {
    const double x = (v == 1 || v == 2 || v == 5 || v == 6) ? 1 : -1,
                 y = (v == 2 || v == 3 || v == 6 || v == 7) ? 1 : -1, z = v >= 4 ? 1 : -1;
    s += fmt::format("v {} {} {}\n", c.x() + h.x() * x, c.y() + h.y() * y, c.z() + h.z() * z);
  }
  for (const auto& f : kFaces) s += fmt::format("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1);
  if (degenerate) s += "f 1 2 1\n";
  return s;
}

// the same box as binary STL (what MuJoCo 2.2 reads)
std::string box_stl(Eigen::Vector3d h) {
  const geometry::TriangleMesh m = geometry::TriangleMesh::box({2 * h.x(), 2 * h.y(), 2 * h.z()});
  std::string s(80, ' ');
  const uint32_t n = uint32_t(m.num_faces());
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (int f = 0; f < m.num_faces(); ++f) {
    float rec[12] = {0, 0, 0};
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c) rec[3 + 3 * k + c] = float(m.vertices(m.faces(f, k), c));
    s.append(reinterpret_cast<const char*>(rec), sizeof rec);
    s.append(2, '\0');
  }
  return s;
}

// palm: an OBJ through package:// (search path), finger: a relative OBJ, finger2 mimics
// the finger joint, tip: a box primitive
std::string hand_urdf(double finger_x = 0.04) {
  return fmt::format(R"(<?xml version="1.0"?>
<robot name="cachehand">
  <link name="palm"><visual><geometry><mesh filename="package://cachehand/meshes/palm.obj"/></geometry></visual></link>
  <link name="finger"><visual><geometry><mesh filename="meshes/finger.obj" scale="1 1 1.5"/></geometry></visual></link>
  <link name="finger2"><visual><geometry><mesh filename="meshes/finger.obj"/></geometry></visual></link>
  <link name="tip"><visual><geometry><box size="0.01 0.01 0.01"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="finger"/>
    <origin xyz="{} 0.01 0"/><axis xyz="0 1 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="palm"/><child link="finger2"/>
    <origin xyz="0.04 -0.01 0"/><axis xyz="0 1 0"/><limit lower="0" upper="1.5" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="0.5"/></joint>
  <joint name="j3" type="prismatic"><parent link="finger"/><child link="tip"/>
    <origin xyz="0.02 0 0"/><axis xyz="1 0 0"/><limit lower="0" upper="0.01" effort="1" velocity="1"/></joint>
</robot>
)",
                     finger_x);
}

constexpr const char* kUrdfSpec = R"(name: cachehand
kind: dexterous_hand
model: ../model/hand.urdf
mesh_search_path: [../model/search]
points: 300
sides:
  right:
    root_link: palm
    frame: {xyz: [0.01, 0, 0]}
    links: [palm, finger, finger2, tip]
)";

// an MJCF whose mesh asset comes from an included file and a meshdir
constexpr const char* kMjcf = R"(<mujoco model="cachemj">
  <compiler angle="radian" meshdir="meshes" autolimits="true"/>
  <include file="assets.xml"/>
  <worldbody>
    <body name="base">
      <geom type="mesh" mesh="block" pos="0.02 0 0"/>
      <body name="arm" pos="0.05 0 0">
        <joint name="hinge" type="hinge" axis="0 0 1" range="-1 1"/>
        <geom type="capsule" size="0.01 0.02" pos="0.03 0 0" euler="0 1.5707963267948966 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
)";
constexpr const char* kMjcfAssets = R"(<mujoco><asset><mesh name="block" file="block.stl"/></asset></mujoco>
)";
constexpr const char* kMjcfSpec = R"(name: cachemj
kind: dexterous_hand
model: hand.xml
points: 256
sides:
  left:
    root_link: base
    frame: {xyz: [0, 0, 0]}
    links: [base, arm]
)";

// joint vectors within limits, the same for equal models
std::vector<std::vector<double>> poses_of(const Embodiment& e) {
  Rng rng(3, "startup-cache", -1, 1, Purpose::kSynthetic);
  std::vector<std::vector<double>> qs{e.neutral()};
  for (int k = 0; k < 4; ++k) {
    std::vector<double> q = e.neutral();
    for (int i = 0; i < e.model().num_positions(); ++i) {
      const JointInfo& j = e.model().position_joint(i);
      q[i] = j.limited ? rng.uniform(j.lower, j.upper) : rng.uniform(-3, 3);
    }
    qs.push_back(q);
  }
  return qs;
}

template <typename M>
bool same_bytes(const M& a, const M& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(), size_t(a.size()) * sizeof(typename M::Scalar)) == 0);
}

// the model, the samples and the posed clouds of every side, bit for bit
void expect_identical(const Embodiment& a, const Embodiment& b, const std::string& what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(a.model().num_links(), b.model().num_links());
  for (int l = 0; l < a.model().num_links(); ++l) {
    EXPECT_EQ(a.model().link(l).name, b.model().link(l).name);
    EXPECT_TRUE(same_bytes(a.model().link(l).surface.vertices, b.model().link(l).surface.vertices)) << l;
    EXPECT_TRUE(same_bytes(a.model().link(l).surface.faces, b.model().link(l).surface.faces)) << l;
    EXPECT_EQ(a.model().link(l).closed, b.model().link(l).closed) << l;
  }
  ASSERT_EQ(a.model().num_positions(), b.model().num_positions());
  for (const Side s : kSides) {
    ASSERT_EQ(a.has_side(s), b.has_side(s));
    if (!a.has_side(s)) continue;
    EXPECT_TRUE(same_bytes(a.cloud(s).link_points(), b.cloud(s).link_points()));
    EXPECT_EQ(a.cloud(s).part_ids(), b.cloud(s).part_ids());
    EXPECT_EQ(a.cloud(s).allocation(), b.cloud(s).allocation());
    auto wa = a.make_workspace(), wb = b.make_workspace();
    for (const auto& q : poses_of(a)) {
      geometry::Points3f xa(a.num_points(), 3), xb(b.num_points(), 3);
      std::vector<uint8_t> pa(a.num_points()), pb(b.num_points());
      ASSERT_TRUE(a.compute_cloud(q, s, *wa, {xa.data(), size_t(xa.size())}, pa).is_ok());
      ASSERT_TRUE(b.compute_cloud(q, s, *wb, {xb.data(), size_t(xb.size())}, pb).is_ok());
      EXPECT_TRUE(same_bytes(xa, xb));
      EXPECT_EQ(pa, pb);
    }
  }
}

std::shared_ptr<const Embodiment> load(const fs::path& spec, LoadOptions o = {}) {
  auto e = Embodiment::load(spec, o);
  EXPECT_TRUE(e.is_ok()) << e.status().to_string();
  return e.is_ok() ? *e : nullptr;
}

std::shared_ptr<const Embodiment> load_uncached(const fs::path& spec, LoadOptions o = {}) {
  o.cache = false;
  return load(spec, o);
}

class StartupCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* old = std::getenv("GALA_CACHE_DIR");
    if (old) saved_ = old;
    const std::string tag = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = test_support::scratch_dir("startup_cache_" + tag);
    cache_ = dir_ / "cache";
    ::setenv("GALA_CACHE_DIR", cache_.c_str(), 1);
  }
  void TearDown() override {
    if (saved_) {
      ::setenv("GALA_CACHE_DIR", saved_->c_str(), 1);
    } else {
      ::unsetenv("GALA_CACHE_DIR");
    }
  }
  // the URDF hand of hand_urdf() with its spec; returns the spec folder
  fs::path write_urdf_hand() {
    write(dir_ / "model/hand.urdf", hand_urdf());
    write(dir_ / "model/search/meshes/palm.obj", box_obj({0.03, 0.02, 0.01}, {0.01, 0, 0}));
    write(dir_ / "model/meshes/finger.obj", box_obj({0.02, 0.006, 0.006}, {0.02, 0, 0}));
    write(dir_ / "spec/embodiment.yaml", kUrdfSpec);
    return dir_ / "spec";
  }
  fs::path write_mjcf_hand() {
    write(dir_ / "mj/hand.xml", kMjcf);
    write(dir_ / "mj/assets.xml", kMjcfAssets);
    write(dir_ / "mj/meshes/block.stl", box_stl({0.02, 0.015, 0.01}));
    write(dir_ / "mj/embodiment.yaml", kMjcfSpec);
    return dir_ / "mj";
  }
  std::vector<fs::path> entries() const {
    std::vector<fs::path> out;
    std::error_code ec;
    for (const auto& f : fs::directory_iterator(cache_ / "embodiment", ec))
      if (f.path().extension() == ".gemb") out.push_back(f.path());
    return out;
  }
  fs::path dir_, cache_;
  std::optional<std::string> saved_;
};

struct Variant {
  const char* name;
  LoadOptions options;
};

std::vector<Variant> variants() {
  Variant fps{"fps", {}}, cull{"cull", {}};
  fps.options.cloud.mode = CloudMode::kFarthestPoint;
  fps.options.cloud.fps_oversample = 3;
  fps.options.points = 200;
  cull.options.cloud.cull_buried = true;
  return {{"default", {}}, fps, cull};
}

// a cold load writes the entry, a warm one hits it; both equal the uncached load
void expect_cold_then_warm(const fs::path& spec, const LoadOptions& o, const std::string& what) {
  const auto ref = load_uncached(spec, o);
  const StartupCacheCounts c0 = startup_cache_counts();
  const auto cold = load(spec, o);
  const StartupCacheCounts c1 = startup_cache_counts();
  const auto warm = load(spec, o);
  const StartupCacheCounts c2 = startup_cache_counts();
  ASSERT_TRUE(ref && cold && warm) << what;
  EXPECT_EQ(c1.misses - c0.misses, 1) << what;
  EXPECT_EQ(c1.writes - c0.writes, 1) << what;
  EXPECT_EQ(c2.hits - c1.hits, 1) << what;
  EXPECT_EQ(c2.writes, c1.writes) << what;
  EXPECT_EQ(c2.rejected, c0.rejected) << what;
  expect_identical(*ref, *cold, what + " (cold)");
  expect_identical(*ref, *warm, what + " (warm)");
}

TEST_F(StartupCacheTest, ShippedEmbodimentsFromTheCacheAreBitIdentical) {
  int specs = 0;
  for (const auto& d : fs::directory_iterator(shipped_dir())) {
    if (!fs::exists(d.path() / "embodiment.yaml")) continue;
    ++specs;
    for (const auto& v : variants())
      expect_cold_then_warm(d.path(), v.options, d.path().filename().string() + "/" + v.name);
  }
  EXPECT_GE(specs, 6);
  EXPECT_EQ(entries().size(), size_t(3 * specs));
}

TEST_F(StartupCacheTest, UrdfAndMjcfWrittenHereAreBitIdentical) {
  const fs::path urdf = write_urdf_hand(), mjcf = write_mjcf_hand();
  for (const auto& v : variants()) {
    expect_cold_then_warm(urdf, v.options, std::string("urdf/") + v.name);
    expect_cold_then_warm(mjcf, v.options, std::string("mjcf/") + v.name);
  }
  // the other options and the seed are part of the key
  LoadOptions points;
  points.points = 120;
  expect_cold_then_warm(urdf, points, "urdf/points");
  LoadOptions no_repair;
  no_repair.repair_meshes = false;
  expect_cold_then_warm(urdf, no_repair, "urdf/no-repair");
  EmbodimentSpec spec = value_or_throw(load_spec(urdf));
  spec.seed = 99;
  const StartupCacheCounts before = startup_cache_counts();
  auto seeded = Embodiment::from_spec(spec);
  ASSERT_TRUE(seeded.is_ok());
  EXPECT_EQ(startup_cache_counts().misses - before.misses, 1);
  EXPECT_FALSE(same_bytes((*seeded)->cloud(Side::kRight).link_points(), load(urdf)->cloud(Side::kRight).link_points()));
}

// one load after an edit: a miss whose result equals the uncached load of the edited files
void expect_miss_after_edit(const fs::path& spec, const std::string& what) {
  const StartupCacheCounts before = startup_cache_counts();
  const auto e = load(spec);
  EXPECT_EQ(startup_cache_counts().misses - before.misses, 1) << what;
  EXPECT_EQ(startup_cache_counts().hits, before.hits) << what;
  ASSERT_TRUE(e);
  expect_identical(*load_uncached(spec), *e, what);
  const StartupCacheCounts after = startup_cache_counts();
  load(spec);
  EXPECT_EQ(startup_cache_counts().hits - after.hits, 1) << what << ": the rebuilt entry is used next";
}

TEST_F(StartupCacheTest, EditingTheSpecTheModelOrAMeshMisses) {
  const fs::path spec = write_urdf_hand();
  const auto original = load(spec);
  write(spec / "embodiment.yaml", std::string(kUrdfSpec) + "# edited\n");
  expect_miss_after_edit(spec, "spec comment");
  write(dir_ / "model/hand.urdf", hand_urdf(0.045));
  expect_miss_after_edit(spec, "model");
  write(dir_ / "model/meshes/finger.obj", box_obj({0.02, 0.007, 0.006}, {0.02, 0, 0}));
  expect_miss_after_edit(spec, "mesh");
  const int finger = original->model().find_link("finger");
  EXPECT_FALSE(
      same_bytes(original->model().link(finger).surface.vertices, load(spec)->model().link(finger).surface.vertices));
  // a file appearing where package:// looks first now shadows the mesh that was found
  write(dir_ / "model/search/cachehand/meshes/palm.obj", box_obj({0.03, 0.02, 0.02}, {0.01, 0, 0}));
  expect_miss_after_edit(spec, "shadowing mesh");
}

TEST_F(StartupCacheTest, EditingAnMjcfMeshOrIncludedFileMisses) {
  const fs::path spec = write_mjcf_hand();
  load(spec);
  write(dir_ / "mj/meshes/block.stl", box_stl({0.02, 0.015, 0.012}));
  expect_miss_after_edit(spec, "mjcf mesh");
  write(dir_ / "mj/assets.xml", std::string(kMjcfAssets) + "<!-- edited -->\n");
  expect_miss_after_edit(spec, "mjcf include");
  write(dir_ / "mj/hand.xml", std::string(kMjcf) + "<!-- edited -->\n");
  expect_miss_after_edit(spec, "mjcf model");
}

// loads `spec` over a damaged entry: a warning, the entry rejected, rebuilt and rewritten
void expect_rejected_and_rebuilt(const fs::path& spec, const std::string& what) {
  const auto ref = load_uncached(spec);
  const StartupCacheCounts before = startup_cache_counts();
  ::testing::internal::CaptureStderr();
  const auto e = load(spec);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_THAT(err, HasSubstr("start-up cache: ignoring damaged entry")) << what;
  EXPECT_EQ(startup_cache_counts().rejected - before.rejected, 1) << what;
  EXPECT_EQ(startup_cache_counts().writes - before.writes, 1) << what;
  ASSERT_TRUE(e);
  expect_identical(*ref, *e, what);
  const StartupCacheCounts after = startup_cache_counts();
  expect_identical(*ref, *load(spec), what + " (after the rewrite)");
  EXPECT_EQ(startup_cache_counts().hits - after.hits, 1) << what;
  EXPECT_EQ(startup_cache_counts().rejected, after.rejected) << what;
}

TEST_F(StartupCacheTest, TruncatedOrFlippedEntriesAreRejectedAndRebuilt) {
  for (const fs::path& spec : {write_urdf_hand(), write_mjcf_hand()}) {
    const std::string name = load(spec)->name();
    std::vector<fs::path> found;
    for (const auto& f : entries())
      if (f.filename().string().rfind(name + "-", 0) == 0) found.push_back(f);
    ASSERT_EQ(found.size(), 1u) << name;
    const fs::path entry = found[0];
    const std::string good = read(entry);
    write(entry, good.substr(0, good.size() / 2));
    expect_rejected_and_rebuilt(spec, name + ": truncated");
    EXPECT_EQ(read(entry), good) << "the rewritten entry is the same bytes";
    for (size_t at : {size_t(3), size_t(9), size_t(20), size_t(33), good.size() / 2, good.size() - 3}) {
      std::string bad = good;
      bad[at] = char(bad[at] ^ 0x10);
      write(entry, bad);
      expect_rejected_and_rebuilt(spec, fmt::format("{}: byte {} flipped", name, at));
    }
    write(entry, "");
    expect_rejected_and_rebuilt(spec, name + ": empty file");
  }
}

TEST_F(StartupCacheTest, ConcurrentThreadsLeaveAValidEntry) {
  const fs::path spec = write_urdf_hand();
  const auto ref = load_uncached(spec);
  const StartupCacheCounts before = startup_cache_counts();
  std::vector<std::shared_ptr<const Embodiment>> got(8);
  std::vector<std::thread> threads;
  for (size_t t = 0; t < got.size(); ++t)
    threads.emplace_back([&, t] {
      for (int k = 0; k < 3; ++k) {
        auto e = Embodiment::load(spec);
        got[t] = e.is_ok() ? *e : nullptr;
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(startup_cache_counts().rejected, before.rejected);
  for (const auto& e : got) {
    ASSERT_TRUE(e);
    expect_identical(*ref, *e, "thread");
  }
  ASSERT_EQ(entries().size(), 1u);
  const StartupCacheCounts after = startup_cache_counts();
  expect_identical(*ref, *load(spec), "after the threads");
  EXPECT_EQ(startup_cache_counts().hits - after.hits, 1);
  // no temporaries left behind
  for (const auto& f : fs::directory_iterator(cache_ / "embodiment"))
    EXPECT_EQ(f.path().extension(), ".gemb") << f.path();
}

// run by ConcurrentProcessesLeaveAValidEntry in child processes of this test binary
TEST(StartupCacheChild, LoadsTheSpecGivenByTheParent) {
  const char* spec = std::getenv("GALA_STARTUP_CACHE_CHILD_SPEC");
  if (!spec) GTEST_SKIP() << "only in the child processes of ConcurrentProcessesLeaveAValidEntry";
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(Embodiment::load(spec).is_ok());
}

TEST_F(StartupCacheTest, ConcurrentProcessesLeaveAValidEntry) {
  const fs::path spec = write_mjcf_hand();
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const std::string cmd = "GALA_STARTUP_CACHE_CHILD_SPEC=" + spec.string() + " " + self +
                          " --gtest_filter=StartupCacheChild.LoadsTheSpecGivenByTheParent > /dev/null 2>&1";
  std::vector<std::thread> children;
  std::vector<int> codes(4, -1);
  for (size_t i = 0; i < codes.size(); ++i)
    children.emplace_back([&, i] {
      const int status = std::system(cmd.c_str());
      codes[i] = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    });
  for (auto& c : children) c.join();
  for (int code : codes) EXPECT_EQ(code, 0);
  ASSERT_EQ(entries().size(), 1u);
  const StartupCacheCounts before = startup_cache_counts();
  expect_identical(*load_uncached(spec), *load(spec), "after the processes");
  EXPECT_EQ(startup_cache_counts().hits - before.hits, 1);
  EXPECT_EQ(startup_cache_counts().rejected, before.rejected);
}

TEST_F(StartupCacheTest, CacheOffWritesNothing) {
  const fs::path spec = write_urdf_hand();
  const auto ref = load_uncached(spec);
  ::setenv("GALA_CACHE_DIR", "off", 1);
  EXPECT_TRUE(startup_cache_folder().empty());
  const StartupCacheCounts before = startup_cache_counts();
  expect_identical(*ref, *load(spec), "GALA_CACHE_DIR=off");
  expect_identical(*ref, *load(spec), "GALA_CACHE_DIR=off, again");
  ::setenv("GALA_CACHE_DIR", cache_.c_str(), 1);
  expect_identical(*ref, *load_uncached(spec), "LoadOptions::cache = false");
  const StartupCacheCounts after = startup_cache_counts();
  EXPECT_EQ(after.hits, before.hits);
  EXPECT_EQ(after.misses, before.misses);
  EXPECT_EQ(after.writes, before.writes);
  EXPECT_FALSE(fs::exists(cache_));
}

TEST_F(StartupCacheTest, AnUnusableFolderIsSkippedWithOneWarning) {
  const fs::path spec = write_urdf_hand();
  const auto ref = load_uncached(spec);
  write(dir_ / "a_file", "not a folder");
  ::setenv("GALA_CACHE_DIR", (dir_ / "a_file" / "cache").c_str(), 1);
  ::testing::internal::CaptureStderr();
  const auto a = load(spec), b = load(spec);
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(a && b);
  expect_identical(*ref, *a, "unusable folder");
  expect_identical(*ref, *b, "unusable folder, again");
  // one warning per process (an earlier test may have had it already)
  size_t warnings = 0;
  for (size_t at = err.find("start-up cache:"); at != std::string::npos; at = err.find("start-up cache:", at + 1))
    ++warnings;
  EXPECT_LE(warnings, 1u) << err;
}

TEST_F(StartupCacheTest, FolderRules) {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  const char* home = std::getenv("HOME");
  const std::optional<std::string> saved_xdg = xdg ? std::optional<std::string>(xdg) : std::nullopt;
  const std::optional<std::string> saved_home = home ? std::optional<std::string>(home) : std::nullopt;
  EXPECT_EQ(startup_cache_folder(), cache_);
  ::unsetenv("GALA_CACHE_DIR");
  ::setenv("XDG_CACHE_HOME", "/xdg/cache", 1);
  ::setenv("HOME", "/home/someone", 1);
  EXPECT_EQ(startup_cache_folder(), fs::path("/xdg/cache/gala"));
  ::unsetenv("XDG_CACHE_HOME");
  EXPECT_EQ(startup_cache_folder(), fs::path("/home/someone/.cache/gala"));
  ::setenv("GALA_CACHE_DIR", "off", 1);
  EXPECT_TRUE(startup_cache_folder().empty());
  if (saved_xdg) ::setenv("XDG_CACHE_HOME", saved_xdg->c_str(), 1);
  if (saved_home) {
    ::setenv("HOME", saved_home->c_str(), 1);
  } else {
    ::unsetenv("HOME");
  }
}

TEST_F(StartupCacheTest, LoadWarningsAreRepeatedFromTheCache) {
  const fs::path spec = write_urdf_hand();
  write(dir_ / "model/meshes/finger.obj", box_obj({0.02, 0.006, 0.006}, {0.02, 0, 0}, /*degenerate=*/true));
  auto warnings_of_a_load = [&] {
    ::testing::internal::CaptureStderr();
    load(spec);
    return ::testing::internal::GetCapturedStderr();
  };
  const std::string cold = warnings_of_a_load();
  EXPECT_THAT(cold, HasSubstr("removed 1 degenerate faces"));
  const StartupCacheCounts before = startup_cache_counts();
  const std::string warm = warnings_of_a_load();
  EXPECT_EQ(startup_cache_counts().hits - before.hits, 1);
  EXPECT_EQ(warm, cold);
}

TEST_F(StartupCacheTest, GalaConvertUsesTheCacheUnlessToldNot) {
  const fs::path spec = write_urdf_hand();
  std::string csv = "time,j1,j3\n";
  for (int f = 0; f < 5; ++f) csv += fmt::format("{},{},{}\n", 0.1 * f, 0.2 * f, 0.001 * f);
  write(dir_ / "log.csv", csv);
  auto convert = [&](const std::string& out, const std::string& extra) {
    return test_support::run_tool("gala-convert joints -q " + extra + " -e " + spec.string() + " -o " +
                                  (dir_ / out).string() + " " + (dir_ / "log.csv").string());
  };
  // the tools inherit GALA_CACHE_DIR (set by SetUp) from this process
  const auto no_cache = convert("out_no_cache", "--no-cache");
  ASSERT_EQ(no_cache.code, 0) << no_cache.out;
  EXPECT_TRUE(entries().empty());
  const auto cold = convert("out_cold", ""), warm = convert("out_warm", "");
  ASSERT_EQ(cold.code, 0) << cold.out;
  ASSERT_EQ(warm.code, 0) << warm.out;
  EXPECT_EQ(entries().size(), 1u);
  for (const auto& f : fs::directory_iterator(dir_ / "out_no_cache")) {
    if (f.path().extension() != ".gshard") continue;
    EXPECT_EQ(read(f.path()), read(dir_ / "out_cold" / f.path().filename())) << f.path();
    EXPECT_EQ(read(f.path()), read(dir_ / "out_warm" / f.path().filename())) << f.path();
  }
}

}  // namespace
}  // namespace gala::embodiment
