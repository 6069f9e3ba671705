// Area-weighted surface sampling (exact N points, with face and barycentric coordinates
// so the same samples can be re-evaluated on a deformed mesh), allocation of a point
// budget across parts, and farthest-point sampling.
#pragma once

#include <cstdint>
#include <vector>

#include "core/rng.h"
#include "core/status.h"
#include "geometry/mesh.h"

namespace gala::geometry {

/// Fixed samples on a mesh surface: point i lies on face[i] at barycentric[i].
struct SurfaceSamples {
  std::vector<int32_t> face;                                         ///< face index per sample
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> barycentric;  ///< (w0, w1, w2), sum 1
  Points3f points;                                                   ///< positions on the mesh as sampled

  int size() const { return int(face.size()); }
};

/// Exactly `n` points distributed uniformly by area over the surface of `mesh`, drawn
/// from `rng`. Errors: invalid_argument if n < 0, the mesh is invalid, or its area is 0.
Result<SurfaceSamples> sample_surface(const TriangleMesh& mesh, int n, Rng& rng);

/// Positions of `samples` on a mesh with the same faces and new vertex positions
/// (`vertices` V×3, e.g. a skinned MANO mesh); writes samples.size() rows into `out`.
void interpolate_samples(const Points3d& vertices, const Faces& faces, const SurfaceSamples& samples,
                         Points3f* out);

/// Splits `total` points across parts in proportion to `weights` (e.g. link areas):
/// largest-remainder rounding, ties to the lower index, sums exactly to `total`. Parts
/// with weight > 0 get at least one point while total allows. Errors: negative or
/// non-finite weight, or all weights zero.
Result<std::vector<int>> allocate_by_weight(const std::vector<double>& weights, int total);

/// Indices of `k` points chosen by farthest-point sampling over `points`, starting from
/// `start_index`: each next point maximises its distance to those chosen. Returns
/// min(k, N) indices, deterministic for equal input (ties go to the lowest index).
std::vector<int32_t> farthest_point_sampling(const Eigen::Ref<const Points3f>& points, int k,
                                             int start_index = 0);

}  // namespace gala::geometry
