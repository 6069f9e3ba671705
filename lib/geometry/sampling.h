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
  std::vector<int32_t> face;                                             ///< face index per sample
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> barycentric;  ///< (w0, w1, w2), sum 1
  Points3f points;                                                       ///< positions on the mesh as sampled

  int size() const { return int(face.size()); }
};

/// Exactly `n` points distributed uniformly by area over the surface of `mesh`, drawn
/// from `rng`: three uniforms per sample, in sample order (face, then the two barycentric
/// draws), so equal keys give identical bytes. `points` are the barycentric combination of
/// the stored float weights, exactly what interpolate_samples gives on the same vertices.
/// Errors: invalid_argument if n < 0, the mesh is invalid, or its area is 0.
Result<SurfaceSamples> sample_surface(const TriangleMesh& mesh, int n, Rng& rng);

/// Positions of `samples` on a mesh with the same faces and new vertex positions
/// (`vertices` V×3, e.g. a skinned MANO mesh); resizes `out` to samples.size() rows and
/// writes them. Face indices are not checked: `faces` must be those that were sampled.
void interpolate_samples(const Points3d& vertices, const Faces& faces, const SurfaceSamples& samples, Points3f* out);

/// Samples resolved against their faces once, for repeated interpolation on deformed
/// meshes: sample i is Σ_k weight[3i + k] · row vertex[3i + k], k = 0, 1, 2, with the
/// weights the float barycentrics widened to double.
struct SampleStencil {
  std::vector<int32_t> vertex;  ///< 3 vertex rows per sample (the face's corners)
  std::vector<double> weight;   ///< 3 weights per sample, double(barycentric)

  int size() const { return int(vertex.size() / 3); }
};

/// The stencil of `samples` on `faces` (the faces that were sampled; not checked).
SampleStencil make_sample_stencil(const Faces& faces, const SurfaceSamples& samples);

/// interpolate_samples through a stencil: the same bytes as interpolate_samples(vertices,
/// faces, samples, out) for the faces and samples the stencil was made from, faster
/// (no face lookup, AVX2 where the CPU has it). Vertex rows are not checked.
void interpolate_samples(const Points3d& vertices, const SampleStencil& stencil, Points3f* out);
/// The same into a caller's buffer of stencil.size() × 3 floats, row-major (e.g. a frame's
/// slot of an episode array).
void interpolate_samples(const Points3d& vertices, const SampleStencil& stencil, float* out);

/// Splits `total` points across parts in proportion to `weights` (e.g. link areas):
/// largest-remainder rounding, ties to the lower index, sums exactly to `total`. Parts
/// with weight > 0 get at least one point while total allows. Errors: negative or
/// non-finite weight, all weights zero (or none), or total < 0. When total is smaller than
/// the number of weighted parts, the heaviest parts (ties: lower index) get one point each;
/// otherwise a weighted part left at zero takes one point from the part furthest above
/// its quota.
Result<std::vector<int>> allocate_by_weight(const std::vector<double>& weights, int total);

/// Indices of `k` points chosen by farthest-point sampling over `points`, starting from
/// `start_index`: each next point maximises its distance to those chosen. Returns
/// min(k, N) distinct indices (squared distances compared in float), deterministic for
/// equal input (ties go to the lowest index). k <= 0, an empty cloud or a start_index
/// outside [0, N) give no indices. Points must be finite.
std::vector<int32_t> farthest_point_sampling(const Eigen::Ref<const Points3f>& points, int k, int start_index = 0);

}  // namespace gala::geometry
