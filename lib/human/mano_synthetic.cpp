// Procedural MANO-like hand: tubes for palm and fingers, ring-based joint regressor,
// blended skinning weights, localised pose blend shapes and simple shape blend shapes.
#include "human/mano_synthetic.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/rng.h"

namespace gala::human {
namespace {

constexpr int kPalmRings = 22;
constexpr int kPalmRingSize = 13;
constexpr int kFingerRings = 12;
constexpr int kFingerRingSize = 8;

struct Vert {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  std::array<double, kNumJoints> w{};
  Eigen::Matrix<double, 3, kNumBetas> sd = Eigen::Matrix<double, 3, kNumBetas>::Zero();
};

struct Finger {
  std::array<int, 3> joints;  // MANO joint ids base → tip
  Eigen::Vector3d base;       // first joint (MCP, thumb CMC), metres
  Eigen::Vector3d dir;        // bone direction at rest
  std::array<double, 3> len;  // segment lengths, metres
  double radius;
  Eigen::Vector3d flex_toward;  // direction the tip moves when the finger flexes
};

// finger order in the mesh: index, middle, pinky, ring, thumb (MANO joint order)
std::array<Finger, 5> right_fingers() {
  const Eigen::Vector3d palm_out(0, -1, 0);
  return {{
      {{1, 2, 3},
       {0.092, 0, -0.026},
       Eigen::Vector3d(1, 0, -0.08).normalized(),
       {0.040, 0.024, 0.020},
       0.0090,
       palm_out},
      {{4, 5, 6}, {0.095, 0, -0.005}, Eigen::Vector3d(1, 0, 0.0).normalized(), {0.045, 0.028, 0.022}, 0.0095, palm_out},
      {{7, 8, 9}, {0.082, 0, 0.033}, Eigen::Vector3d(1, 0, 0.15).normalized(), {0.033, 0.019, 0.018}, 0.0080, palm_out},
      {{10, 11, 12},
       {0.090, 0, 0.015},
       Eigen::Vector3d(1, 0, 0.07).normalized(),
       {0.042, 0.027, 0.021},
       0.0090,
       palm_out},
      {{13, 14, 15},
       {0.020, -0.006, -0.028},
       Eigen::Vector3d(0.75, -0.25, -0.62).normalized(),
       {0.040, 0.032, 0.026},
       0.0110,
       Eigen::Vector3d(0.1, -0.6, 0.8).normalized()},
  }};
}

double palm_half_width(double x) { return 0.028 + 0.017 * std::clamp(x / 0.06, 0.0, 1.0); }
double palm_half_thickness(double x) { return 0.015 - 0.002 * std::clamp(x / 0.09, 0.0, 1.0); }
double palm_centre_z(double x) { return 0.0035 * std::clamp(x / 0.09, 0.0, 1.0); }

// adds a closed tube: rings[r] holds the vertex ids of ring r; caps are fans to apexes
void tube_faces(const std::vector<std::vector<int>>& rings, int apex_begin, int apex_end,
                std::vector<Eigen::Vector3i>* faces) {
  const int k = int(rings[0].size());
  for (int m = 0; m < k; ++m) faces->push_back({apex_begin, rings[0][(m + 1) % k], rings[0][m]});
  for (size_t r = 0; r + 1 < rings.size(); ++r)
    for (int m = 0; m < k; ++m) {
      const int a = rings[r][m], b = rings[r][(m + 1) % k], c = rings[r + 1][m], d = rings[r + 1][(m + 1) % k];
      faces->push_back({a, b, d});
      faces->push_back({a, d, c});
    }
  const auto& last = rings.back();
  for (int m = 0; m < k; ++m) faces->push_back({apex_end, last[m], last[(m + 1) % k]});
}

// flips the faces in [first, end) if their signed volume is negative (normals inward)
void orient_outward(const std::vector<Vert>& verts, std::vector<Eigen::Vector3i>* faces, size_t first) {
  double vol = 0;
  for (size_t f = first; f < faces->size(); ++f) {
    const auto& t = (*faces)[f];
    vol += verts[t[0]].p.dot(verts[t[1]].p.cross(verts[t[2]].p));
  }
  if (vol < 0)
    for (size_t f = first; f < faces->size(); ++f) std::swap((*faces)[f][1], (*faces)[f][2]);
}

// the hand mesh before packing: per-vertex data, faces and what the regressor averages
struct HandMesh {
  std::vector<Vert> verts;
  std::vector<Eigen::Vector3i> faces;
  std::array<std::vector<int>, kNumJoints> regressor_ring;  // vertex ring averaged per joint
  std::array<int, 5> tip_vertex{};                          // apex per finger (mesh order)
};

// palm: rings along x, ellipse in (y, z); ring 3 sits at x = 0 around the wrist joint
void add_palm(const std::array<Finger, 5>& fingers, HandMesh* mesh) {
  auto& verts = mesh->verts;
  auto& faces = mesh->faces;
  const size_t first_face = faces.size();
  std::vector<std::vector<int>> rings;
  const int apex0 = int(verts.size());
  verts.push_back({});
  verts.back().p = {-0.021, 0, 0};
  const int apex1 = int(verts.size());
  verts.push_back({});
  verts.back().p = {0.096, 0, palm_centre_z(0.09)};
  for (int i = 0; i < kPalmRings; ++i) {
    const double x = -0.015 + 0.005 * i;
    std::vector<int> ring;
    for (int m = 0; m < kPalmRingSize; ++m) {
      const double th = 2.0 * M_PI * m / kPalmRingSize;
      Vert v;
      v.p = {x, palm_half_thickness(x) * std::sin(th), palm_centre_z(x) + palm_half_width(x) * std::cos(th)};
      ring.push_back(int(verts.size()));
      verts.push_back(v);
    }
    if (i == 3) mesh->regressor_ring[0] = ring;
    rings.push_back(ring);
  }
  tube_faces(rings, apex0, apex1, &faces);
  orient_outward(verts, &faces, first_face);
  // palm weights: wrist, blending toward the nearest finger base near the knuckles
  for (int id = apex0; id < int(verts.size()); ++id) {
    Vert& v = verts[id];
    const double b = std::clamp((v.p.x() - 0.07) / 0.04, 0.0, 0.5);
    int nearest = 0;
    for (int f = 1; f < 4; ++f)
      if (std::abs(v.p.z() - fingers[f].base.z()) < std::abs(v.p.z() - fingers[nearest].base.z())) nearest = f;
    v.w[0] = 1.0 - b;
    v.w[fingers[nearest].joints[0]] += b;
    const double cz = palm_centre_z(v.p.x());
    v.sd.col(0) = 0.02 * v.p;            // overall scale about the wrist
    v.sd(2, 2) = 0.03 * (v.p.z() - cz);  // palm width
    v.sd(1, 3) = 0.05 * v.p.y();         // thickness
    v.sd(0, 4) = 0.02 * v.p.x();         // palm length
  }
}

// weights along the chain: wrist | joint0 | joint1 | joint2, blended ±h at each joint
void finger_weights_at(const Finger& F, double s, std::array<double, kNumJoints>* wt) {
  const double L1 = F.len[0], L2 = F.len[1];
  const std::array<double, 3> bounds = {0.0, L1, L1 + L2};
  const std::array<int, 4> seg_joint = {0, F.joints[0], F.joints[1], F.joints[2]};
  const double h = 0.004;
  wt->fill(0.0);
  int seg = 0;
  while (seg < 3 && s > bounds[seg]) ++seg;
  for (int k = 0; k < 3; ++k)
    if (std::abs(s - bounds[k]) <= h) {
      const double t = (s - bounds[k] + h) / (2 * h);
      (*wt)[seg_joint[k]] += 1.0 - t;
      (*wt)[seg_joint[k + 1]] += t;
      return;
    }
  (*wt)[seg_joint[seg]] = 1.0;
}

// a finger vertex at p, at arc length s along the bone chain from the ring centred at centre
Vert finger_vertex(const Finger& F, const Eigen::Vector3d& p, const Eigen::Vector3d& centre, double s) {
  Vert v;
  v.p = p;
  finger_weights_at(F, s, &v.w);
  v.sd.col(0) = 0.02 * p;
  if (s > 0) v.sd.col(1) = 0.03 * s * F.dir;  // finger length
  v.sd(2, 2) = 0.03 * (F.base.z() - palm_centre_z(F.base.x()));
  v.sd.col(3) = 0.05 * (p - centre);
  v.sd.col(3).y() += 0.05 * centre.y();
  v.sd(0, 4) = 0.02 * F.base.x();
  return v;
}

// fingers: 12 rings along the bone chain; rings at each joint feed the regressor
void add_finger(const Finger& F, int f, HandMesh* mesh) {
  auto& verts = mesh->verts;
  const double L1 = F.len[0], L2 = F.len[1], L3 = F.len[2], L = L1 + L2 + L3;
  const std::array<double, kFingerRings> stations = {-0.012,
                                                     0.0,
                                                     L1 / 4,
                                                     L1 / 2,
                                                     3 * L1 / 4,
                                                     L1,
                                                     L1 + L2 / 3,
                                                     L1 + 2 * L2 / 3,
                                                     L1 + L2,
                                                     L1 + L2 + L3 / 3,
                                                     L1 + L2 + 2 * L3 / 3,
                                                     L - 0.4 * F.radius};
  const Eigen::Vector3d up(0, 1, 0);
  const Eigen::Vector3d u = (up - up.dot(F.dir) * F.dir).normalized();
  const Eigen::Vector3d w = F.dir.cross(u);
  auto radius_at = [&](double s) { return F.radius * (1.0 - 0.25 * std::clamp(s / L, 0.0, 1.0)); };
  const size_t first_face = mesh->faces.size();
  const int apex0 = int(verts.size());
  {
    const double s = -0.012 - 0.5 * F.radius;
    const Eigen::Vector3d p = F.base + s * F.dir;
    verts.push_back(finger_vertex(F, p, p, s));
  }
  const int apex1 = int(verts.size());
  {
    const Eigen::Vector3d p = F.base + L * F.dir;
    verts.push_back(finger_vertex(F, p, p, L));
  }
  mesh->tip_vertex[f] = apex1;
  std::vector<std::vector<int>> rings;
  for (int r = 0; r < kFingerRings; ++r) {
    const double s = stations[r];
    const Eigen::Vector3d centre = F.base + s * F.dir;
    const double rad = r == kFingerRings - 1 ? 0.7 * radius_at(s) : radius_at(s);
    std::vector<int> ring;
    for (int m = 0; m < kFingerRingSize; ++m) {
      const double ph = 2.0 * M_PI * m / kFingerRingSize;
      ring.push_back(int(verts.size()));
      verts.push_back(finger_vertex(F, centre + rad * (std::cos(ph) * u + std::sin(ph) * w), centre, s));
    }
    if (r == 1) mesh->regressor_ring[F.joints[0]] = ring;
    if (r == 5) mesh->regressor_ring[F.joints[1]] = ring;
    if (r == 8) mesh->regressor_ring[F.joints[2]] = ring;
    rings.push_back(ring);
  }
  tube_faces(rings, apex0, apex1, &mesh->faces);
  orient_outward(verts, &mesh->faces, first_face);
}

// smooth small fields for the remaining shape coefficients
void add_minor_shape_fields(std::vector<Vert>* verts) {
  for (Vert& v : *verts)
    for (int b = 5; b < kNumBetas; ++b) {
      const double ph = 40.0 * v.p.x() + 1.7 * b;
      v.sd(b % 3, b) += 0.002 * std::sin(ph);
      v.sd((b + 1) % 3, b) += 0.001 * std::cos(30.0 * v.p.z() + b);
    }
}

// permutation that puts the fingertip apexes at the smplx tip ids: order[new] = old
std::vector<int> tips_at_smplx_ids(const HandMesh& mesh) {
  const int V = int(mesh.verts.size());
  std::vector<int> order(V);  // order[new] = old
  for (int i = 0; i < V; ++i) order[i] = i;
  // mesh finger order index, middle, pinky, ring, thumb → smplx (thumb, index, middle, ring, pinky)
  const std::array<int, 5> target = {kSmplxTipVertices[1], kSmplxTipVertices[2], kSmplxTipVertices[4],
                                     kSmplxTipVertices[3], kSmplxTipVertices[0]};
  std::vector<int> pos(V);  // pos[old] = new
  for (int i = 0; i < V; ++i) pos[i] = i;
  for (int f = 0; f < 5; ++f) {
    const int old_id = mesh.tip_vertex[f];
    const int cur = pos[old_id], dst = target[f];
    const int displaced = order[dst];
    std::swap(order[cur], order[dst]);
    pos[old_id] = dst;
    pos[displaced] = cur;
  }
  return order;
}

// template, weights, shape blend shapes, faces and regressor in the order `order`
ManoArrays pack_arrays(const HandMesh& mesh, const std::vector<int>& order) {
  const auto& verts = mesh.verts;
  const auto& faces = mesh.faces;
  const auto& regressor_ring = mesh.regressor_ring;
  const int V = int(verts.size());
  std::vector<int> new_of_old(V);
  for (int n = 0; n < V; ++n) new_of_old[order[n]] = n;

  ManoArrays a;
  a.v_template.resize(V, 3);
  a.weights.setZero(V, kNumJoints);
  a.shapedirs.setZero(3 * V, kNumBetas);
  a.posedirs.setZero(3 * V, kNumPoseFeatures);
  for (int n = 0; n < V; ++n) {
    const Vert& v = verts[order[n]];
    a.v_template.row(n) = v.p.transpose();
    for (int j = 0; j < kNumJoints; ++j) a.weights(n, j) = v.w[j];
    for (int c = 0; c < 3; ++c) a.shapedirs.row(3 * n + c) = v.sd.row(c);
  }
  a.faces.resize(Eigen::Index(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) a.faces(Eigen::Index(f), k) = new_of_old[faces[f][k]];
  a.j_regressor.setZero(kNumJoints, V);
  for (int j = 0; j < kNumJoints; ++j)
    for (int old_id : regressor_ring[j]) a.j_regressor(j, new_of_old[old_id]) = 1.0 / double(regressor_ring[j].size());
  return a;
}

// pose blend shapes: vertex v responds to joint j's (R − I) only if j skins it
void add_pose_blend_shapes(Rng* rng, ManoArrays* a) {
  const int V = int(a->v_template.rows());
  for (int n = 0; n < V; ++n)
    for (int j = 1; j < kNumJoints; ++j) {
      const double wj = a->weights(n, j);
      for (int e = 0; e < 9; ++e)
        for (int c = 0; c < 3; ++c) {
          const double g = rng->uniform(-1.0, 1.0);
          if (wj > 0) a->posedirs(3 * n + c, 9 * (j - 1) + e) = 0.002 * wj * g;
        }
    }
}

// articulation: flexion axes per joint, hands_mean slightly flexed, PCA basis
void add_articulation(const std::array<Finger, 5>& fingers, Rng* rng, ManoArrays* a) {
  Eigen::Matrix<double, kNumArticulation, 1> flex = Eigen::Matrix<double, kNumArticulation, 1>::Zero();
  a->hands_mean.setZero(kNumArticulation);
  for (const Finger& F : fingers) {
    const Eigen::Vector3d axis = F.dir.cross(F.flex_toward).normalized();
    const std::array<double, 3> mean_angle = {0.20, 0.15, 0.10};
    for (int k = 0; k < 3; ++k) {
      flex.segment<3>(3 * (F.joints[k] - 1)) = axis;
      a->hands_mean.segment<3>(3 * (F.joints[k] - 1)) = mean_angle[k] * axis;
    }
  }
  a->hands_components.setZero(kNumArticulation, kNumArticulation);
  std::vector<Eigen::Matrix<double, kNumArticulation, 1>> basis;
  basis.push_back(flex.normalized());
  while (int(basis.size()) < kNumArticulation) {
    Eigen::Matrix<double, kNumArticulation, 1> x;
    for (int i = 0; i < kNumArticulation; ++i) x[i] = rng->normal();
    for (int pass = 0; pass < 2; ++pass)
      for (const auto& b : basis) x -= x.dot(b) * b;
    if (x.norm() > 1e-6) basis.push_back(x.normalized());
  }
  for (int k = 0; k < kNumArticulation; ++k) a->hands_components.row(k) = basis[k].transpose();
}

// the left hand: the right one mirrored in x (faces flipped to stay outward)
void mirror_to_left(const SyntheticManoOptions& options, ManoArrays* a) {
  const int V = int(a->v_template.rows());
  const Eigen::Vector3d s(-1, 1, 1);
  for (int n = 0; n < V; ++n) {
    a->v_template(n, 0) *= -1;
    if (!options.left_shapedirs_defect) a->shapedirs.row(3 * n) *= -1;
    for (int c = 0; c < 3; ++c)
      for (int j = 1; j < kNumJoints; ++j)
        for (int r = 0; r < 3; ++r)
          for (int q = 0; q < 3; ++q) a->posedirs(3 * n + c, 9 * (j - 1) + 3 * r + q) *= s[c] * s[r] * s[q];
  }
  for (Eigen::Index f = 0; f < a->faces.rows(); ++f) std::swap(a->faces(f, 1), a->faces(f, 2));
  for (int j = 0; j < kNumPoseJoints; ++j) {
    a->hands_mean.segment<2>(3 * j + 1) *= -1;
    a->hands_components.middleCols<2>(3 * j + 1) *= -1;
  }
}

}  // namespace

ManoArrays make_synthetic_mano_arrays(Side side, const SyntheticManoOptions& options) {
  HandMesh mesh;
  const auto fingers = right_fingers();
  add_palm(fingers, &mesh);
  for (int f = 0; f < 5; ++f) add_finger(fingers[f], f, &mesh);
  add_minor_shape_fields(&mesh.verts);
  ManoArrays a = pack_arrays(mesh, tips_at_smplx_ids(mesh));

  Rng rng(options.seed, "synthetic-mano", -1, int(Side::kRight), Purpose::kSynthetic);
  add_pose_blend_shapes(&rng, &a);
  add_articulation(fingers, &rng, &a);
  if (side == Side::kLeft) mirror_to_left(options, &a);
  return a;
}

Result<ManoModel> make_synthetic_mano(Side side, const SyntheticManoOptions& options) {
  return ManoModel::create(make_synthetic_mano_arrays(side, options), side);
}

}  // namespace gala::human
