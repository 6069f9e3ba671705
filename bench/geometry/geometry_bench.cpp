// Geometry hot paths at the sizes a conversion uses: 1024-point surface samples and
// re-evaluation, point transforms, FPS 8192 → 1024 (ours vs PCL), Chamfer 1024 × 1024.
#include <benchmark/benchmark.h>

#include <vector>

#include "geometry/chamfer.h"
#include "geometry/sampling.h"
#include "geometry/transform.h"
#include "pcl_fps.h"

namespace gala::geometry {
namespace {

Rng bench_rng(uint64_t seed) { return Rng(seed, "bench", 0, 1, Purpose::kSynthetic); }

// ~1.5k faces: a 1280-face sphere, a 256-face cylinder and a box, like a link mesh
TriangleMesh link_mesh() {
  TriangleMesh m = TriangleMesh::sphere(0.03, 3);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.05, 0, 0);
  m.append(TriangleMesh::cylinder(0.01, 0.08, 64).transformed(T));
  T.translation() = Eigen::Vector3d(-0.05, 0, 0);
  m.append(TriangleMesh::box({0.02, 0.03, 0.04}).transformed(T));
  return m;
}

Points3f random_cloud(int n, uint64_t seed) {
  Rng rng = bench_rng(seed);
  Points3f p(n, 3);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) p(i, k) = float(rng.uniform(-0.1, 0.1));
  }
  return p;
}

void BM_SampleSurface1024(benchmark::State& state) {
  const TriangleMesh mesh = link_mesh();
  for (auto _ : state) {
    Rng rng = bench_rng(1);
    auto s = sample_surface(mesh, 1024, rng);
    benchmark::DoNotOptimize(s);
  }
  state.counters["faces"] = mesh.num_faces();
}
BENCHMARK(BM_SampleSurface1024)->Unit(benchmark::kMicrosecond);

void BM_InterpolateSamples1024(benchmark::State& state) {
  const TriangleMesh mesh = link_mesh();
  Rng rng = bench_rng(2);
  const SurfaceSamples s = value_or_throw(sample_surface(mesh, 1024, rng));
  Points3f out;
  for (auto _ : state) {
    interpolate_samples(mesh.vertices, mesh.faces, s, &out);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_InterpolateSamples1024)->Unit(benchmark::kMicrosecond);

void BM_TransformPoints1024(benchmark::State& state) {
  const Points3f in = random_cloud(1024, 3);
  Points3f out(1024, 3);
  Rng rng = bench_rng(4);
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = random_rotation(rng).cast<float>();
  T.translation() = Eigen::Vector3f(0.1f, 0.2f, 0.3f);
  for (auto _ : state) {
    transform_points(T, in.data(), out.data(), 1024);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_TransformPoints1024)->Unit(benchmark::kMicrosecond);

void BM_FarthestPointSampling8192To1024_Gala(benchmark::State& state) {
  const Points3f cloud = random_cloud(8192, 5);
  for (auto _ : state) {
    auto idx = farthest_point_sampling(cloud, 1024, 0);
    benchmark::DoNotOptimize(idx.data());
  }
}
BENCHMARK(BM_FarthestPointSampling8192To1024_Gala)->Unit(benchmark::kMillisecond);

void BM_FarthestPointSampling8192To1024_Pcl(benchmark::State& state) {
  const Points3f cloud = random_cloud(8192, 5);
  void* pcl_cloud = bench::pcl_make_cloud(cloud.data(), cloud.rows());
  for (auto _ : state) {
    auto idx = bench::pcl_farthest_point_sampling(pcl_cloud, 1024, 0);
    benchmark::DoNotOptimize(idx.data());
  }
  bench::pcl_free_cloud(pcl_cloud);
}
BENCHMARK(BM_FarthestPointSampling8192To1024_Pcl)->Unit(benchmark::kMillisecond);

void BM_Chamfer1024(benchmark::State& state) {
  const Points3f a = random_cloud(1024, 6), b = random_cloud(1024, 7);
  ChamferOptions opt;
  opt.brute_force_max_pairs = state.range(0) ? 0 : INT64_MAX;
  for (auto _ : state) {
    auto r = chamfer_distance(a, {}, b, {}, opt);
    benchmark::DoNotOptimize(r);
  }
  state.SetLabel(state.range(0) ? "kd-tree" : "brute force");
}
BENCHMARK(BM_Chamfer1024)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace gala::geometry
