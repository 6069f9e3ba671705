// Validation of MANO arrays and the derived data used by skinning and fitting.
#include "human/mano_model.h"

#include <fmt/format.h>

#include <cmath>

namespace gala::human {

const std::array<std::string_view, kNumKeypoints>& openpose_keypoint_names() {
  static const std::array<std::string_view, kNumKeypoints> kNames = {
      "wrist",     "thumb_cmc", "thumb_mcp",  "thumb_ip",   "thumb_tip",  "index_mcp",  "index_pip",
      "index_dip", "index_tip", "middle_mcp", "middle_pip", "middle_dip", "middle_tip", "ring_mcp",
      "ring_pip",  "ring_dip",  "ring_tip",   "pinky_mcp",  "pinky_pip",  "pinky_dip",  "pinky_tip"};
  return kNames;
}

Keypoints21 mano_to_openpose(const Keypoints21& m) {
  Keypoints21 o;
  for (int i = 0; i < kNumKeypoints; ++i) o.row(i) = m.row(kManoToOpenPose[i]);
  return o;
}

Keypoints21 openpose_to_mano(const Keypoints21& o) {
  Keypoints21 m;
  for (int i = 0; i < kNumKeypoints; ++i) m.row(kManoToOpenPose[i]) = o.row(i);
  return m;
}

namespace {

Status shape_error(std::string_view field, std::string_view got, std::string_view expected) {
  return invalid_argument(fmt::format("{} has shape {}, expected {}", field, got, expected),
                          {.field = std::string(field)});
}

std::string dims(Eigen::Index r, Eigen::Index c) { return fmt::format("{}×{}", r, c); }

template <typename M>
Status check_finite(const M& m, std::string_view field) {
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      if (!std::isfinite(double(m(i, j))))
        return invalid_argument(fmt::format("{} has a non-finite value at row {}, column {}", field, i, j),
                                {.field = std::string(field)});
  return Status::ok();
}

// every array has MANO's layout for V vertices, and the kinematic tree is MANO's
Status check_shapes(const ManoArrays& a) {
  const Eigen::Index V = a.v_template.rows();
  if (V < 4) return shape_error("v_template", dims(V, 3), "V×3 with V ≥ 4 (MANO: 778×3)");
  if (a.faces.rows() < 1) return shape_error("f", dims(a.faces.rows(), 3), "F×3 with F ≥ 1 (MANO: 1538×3)");
  if (a.weights.rows() != V || a.weights.cols() != kNumJoints)
    return shape_error("weights", dims(a.weights.rows(), a.weights.cols()), dims(V, kNumJoints));
  if (a.posedirs.rows() != 3 * V || a.posedirs.cols() != kNumPoseFeatures)
    return shape_error("posedirs", fmt::format("{}×3×{}", a.posedirs.rows() / 3, a.posedirs.cols()),
                       fmt::format("{}×3×{}", V, kNumPoseFeatures));
  if (a.shapedirs.rows() != 3 * V || a.shapedirs.cols() != kNumBetas)
    return shape_error("shapedirs", fmt::format("{}×3×{}", a.shapedirs.rows() / 3, a.shapedirs.cols()),
                       fmt::format("{}×3×{}", V, kNumBetas));
  if (a.j_regressor.rows() != kNumJoints || a.j_regressor.cols() != V)
    return shape_error("J_regressor", dims(a.j_regressor.rows(), a.j_regressor.cols()), dims(kNumJoints, V));
  if (a.hands_components.rows() != kNumArticulation || a.hands_components.cols() != kNumArticulation)
    return shape_error("hands_components", dims(a.hands_components.rows(), a.hands_components.cols()),
                       dims(kNumArticulation, kNumArticulation));
  if (a.hands_mean.size() != kNumArticulation)
    return shape_error("hands_mean", std::to_string(a.hands_mean.size()), std::to_string(kNumArticulation));
  if (a.parents != kManoParents)
    return invalid_argument("kintree parents are not MANO's 16-joint tree [-1,0,1,2,0,4,5,0,7,8,0,10,11,0,13,14]",
                            {.field = "kintree_parents"});
  return Status::ok();
}

// finite values, face indices in range, weights and regressor rows that sum to 1, tips in range
Status check_values(const ManoArrays& a, const ManoModelOptions& options) {
  const Eigen::Index V = a.v_template.rows();
  GALA_RETURN_IF_ERROR(check_finite(a.v_template, "v_template"));
  GALA_RETURN_IF_ERROR(check_finite(a.weights, "weights"));
  GALA_RETURN_IF_ERROR(check_finite(a.posedirs, "posedirs"));
  GALA_RETURN_IF_ERROR(check_finite(a.shapedirs, "shapedirs"));
  GALA_RETURN_IF_ERROR(check_finite(a.j_regressor, "J_regressor"));
  GALA_RETURN_IF_ERROR(check_finite(a.hands_components, "hands_components"));
  GALA_RETURN_IF_ERROR(check_finite(a.hands_mean, "hands_mean"));
  for (Eigen::Index f = 0; f < a.faces.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (a.faces(f, k) < 0 || a.faces(f, k) >= V)
        return invalid_argument(fmt::format("f row {} has vertex index {} outside [0, {})", f, a.faces(f, k), V),
                                {.field = "f"});
  for (Eigen::Index v = 0; v < V; ++v) {
    const double s = a.weights.row(v).sum();
    if (std::abs(s - 1.0) > 1e-3 || a.weights.row(v).minCoeff() < -1e-6)
      return invalid_argument(fmt::format("weights row {} sums to {:.6g} (expected 1, all ≥ 0)", v, s),
                              {.field = "weights"});
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const double s = a.j_regressor.row(j).sum();
    if (std::abs(s - 1.0) > 1e-3)
      return invalid_argument(fmt::format("J_regressor row {} sums to {:.6g}, expected 1", j, s),
                              {.field = "J_regressor"});
  }
  for (int t = 0; t < 5; ++t)
    if (options.tip_vertices[t] < 0 || options.tip_vertices[t] >= V)
      return invalid_argument(fmt::format("tip vertex {} is outside [0, {})", options.tip_vertices[t], V),
                              {.field = "tip_vertices"});
  return Status::ok();
}

// millimetres: a real hand spans ~0.2 m; a template far larger is in mm
void convert_millimetres(const ManoModelOptions& options, ManoArrays& a, ManoModelReport& rep) {
  const Eigen::Vector3d extent = a.v_template.colwise().maxCoeff() - a.v_template.colwise().minCoeff();
  if (extent.maxCoeff() > options.millimetre_extent_threshold_m) {
    a.v_template *= 1e-3;
    a.posedirs *= 1e-3;
    a.shapedirs *= 1e-3;
    rep.converted_from_millimetres = true;
    rep.notes.push_back(
        fmt::format("model template spans {:.4g} units: read as millimetres, scaled to metres", extent.maxCoeff()));
  }
}

}  // namespace

Result<ManoModel> ManoModel::create(ManoArrays a, Side side, const ManoModelOptions& options, ManoModelReport* report) {
  ManoModelReport local;
  ManoModelReport& rep = report ? *report : local;
  GALA_RETURN_IF_ERROR(check_shapes(a));
  GALA_RETURN_IF_ERROR(check_values(a, options));
  convert_millimetres(options, a, rep);
  const Eigen::Index V = a.v_template.rows();

  ManoModel m;
  m.side_ = side;
  m.tips_ = options.tip_vertices;
  m.mesh_.vertices = a.v_template;
  m.mesh_.faces = a.faces;
  m.posedirs_f_ = a.posedirs.cast<float>();
  m.shapedirs_f_ = a.shapedirs.cast<float>();
  m.v_template_f_.resize(3 * V);
  for (Eigen::Index v = 0; v < V; ++v)
    for (int c = 0; c < 3; ++c) m.v_template_f_[3 * v + c] = float(a.v_template(v, c));
  for (int j = 0; j < kNumJoints; ++j)
    for (int c = 0; c < 3; ++c) {
      double acc = 0;
      for (Eigen::Index v = 0; v < V; ++v) acc += a.j_regressor(j, v) * a.v_template(v, c);
      m.j_template_[3 * j + c] = acc;
      for (int b = 0; b < kNumBetas; ++b) {
        double sb = 0;
        for (Eigen::Index v = 0; v < V; ++v) sb += a.j_regressor(j, v) * a.shapedirs(3 * v + c, b);
        m.j_shapedirs_(3 * j + c, b) = sb;
      }
    }
  m.w_begin_.assign(V + 1, 0);
  m.dominant_.assign(V, 0);
  for (Eigen::Index v = 0; v < V; ++v) {
    m.w_begin_[v] = int32_t(m.w_joint_.size());
    int best = 0;
    for (int j = 0; j < kNumJoints; ++j) {
      const double w = a.weights(v, j);
      if (w > a.weights(v, best)) best = j;
      if (w != 0.0) {
        m.w_joint_.push_back(uint8_t(j));
        m.w_value_.push_back(float(w));
      }
    }
    m.dominant_[v] = uint8_t(best);
  }
  m.w_begin_[V] = int32_t(m.w_joint_.size());
  m.a_ = std::move(a);
  return m;
}

Joints16 ManoModel::rest_joints(const Eigen::Matrix<double, kNumBetas, 1>& betas) const {
  const Eigen::Matrix<double, kNumJoints * 3, 1> j = j_template_ + j_shapedirs_ * betas;
  Joints16 out;
  for (int i = 0; i < kNumJoints; ++i) out.row(i) << j[3 * i], j[3 * i + 1], j[3 * i + 2];
  return out;
}

Result<bool> fix_left_shapedirs(ManoArrays* left, const ManoArrays& right) {
  if (left->shapedirs.rows() != right.shapedirs.rows() || left->shapedirs.cols() != right.shapedirs.cols())
    return invalid_argument(
        fmt::format("left shapedirs ({}×{}) and right shapedirs ({}×{}) differ in shape", left->shapedirs.rows(),
                    left->shapedirs.cols(), right.shapedirs.rows(), right.shapedirs.cols()),
        {.field = "shapedirs"});
  double diff = 0;
  const Eigen::Index V = left->shapedirs.rows() / 3;
  for (Eigen::Index v = 0; v < V; ++v)
    diff += (left->shapedirs.row(3 * v) - right.shapedirs.row(3 * v)).cwiseAbs().sum();
  if (diff >= 1.0) return false;
  for (Eigen::Index v = 0; v < V; ++v) left->shapedirs.row(3 * v) *= -1.0;
  return true;
}

}  // namespace gala::human
