// The MANO hand model as immutable data: the raw arrays of the official model (template,
// faces, skinning weights, pose and shape blend shapes, joint regressor, PCA basis) plus
// quantities derived once for fast skinning. Loading and saving are in mano_io.h.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "geometry/mesh.h"
#include "geometry/types.h"

namespace gala::human {

inline constexpr int kNumJoints = 16;         ///< wrist + 15 finger joints
inline constexpr int kNumPoseJoints = 15;     ///< joints with an articulation rotation
inline constexpr int kNumPoseFeatures = 135;  ///< 15 × 9 entries of (R − I)
inline constexpr int kNumArticulation = 45;   ///< 15 × 3 axis-angle values
inline constexpr int kNumBetas = 10;          ///< shape coefficients
inline constexpr int kNumKeypoints = 21;      ///< 16 joints + 5 fingertips

/// MANO's kinematic tree: 0 wrist; 1–3 index; 4–6 middle; 7–9 pinky; 10–12 ring;
/// 13–15 thumb (each finger base → tip). Parent of joint j, −1 for the root.
inline constexpr std::array<int, kNumJoints> kManoParents = {-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14};

/// Fingertip vertex ids (thumb, index, middle, ring, pinky) used by vchoutas/smplx and so
/// by HaMeR and WiLoR: the default tip choice of gala.
inline constexpr std::array<int, 5> kSmplxTipVertices = {744, 320, 443, 554, 671};
/// Fingertip vertex ids of hassony2/manopth, right and left models.
inline constexpr std::array<int, 5> kManopthTipVerticesRight = {745, 317, 444, 556, 673};
inline constexpr std::array<int, 5> kManopthTipVerticesLeft = {745, 317, 445, 556, 673};

/// OpenPose order from MANO order: openpose[i] = mano21[kManoToOpenPose[i]], where mano21
/// is the 16 joints followed by the tips (thumb, index, middle, ring, pinky). OpenPose
/// order is wrist, then thumb, index, middle, ring, pinky, each base → tip (4 points).
inline constexpr std::array<int, kNumKeypoints> kManoToOpenPose = {0, 13, 14, 15, 16, 1,  2, 3, 17, 4, 5,
                                                                   6, 18, 10, 11, 12, 19, 7, 8, 9,  20};
/// Names of the 21 keypoints in OpenPose order (wrist, thumb_cmc … pinky_tip).
const std::array<std::string_view, kNumKeypoints>& openpose_keypoint_names();

/// 21 keypoints, one row each, in OpenPose order unless a name says otherwise; metres.
using Keypoints21 = Eigen::Matrix<double, kNumKeypoints, 3, Eigen::RowMajor>;
/// 16 joint positions in MANO joint order, metres.
using Joints16 = Eigen::Matrix<double, kNumJoints, 3, Eigen::RowMajor>;

/// Reorders keypoints from MANO order (16 joints + 5 tips) to OpenPose order.
Keypoints21 mano_to_openpose(const Keypoints21& mano_order);
/// Inverse of mano_to_openpose.
Keypoints21 openpose_to_mano(const Keypoints21& openpose_order);

/// The arrays of a MANO model as in the official pickle, in metres. V vertices, F faces.
struct ManoArrays {
  geometry::Points3d v_template;                       ///< V×3 rest vertices (flat hand, zero shape), metres
  geometry::Faces faces;                               ///< F×3 vertex indices
  Eigen::MatrixXd weights;                             ///< V×16 skinning weights, rows sum to 1
  Eigen::MatrixXd posedirs;                            ///< (3V)×135: row 3v+c = displacement of coordinate c of
                                                       ///< vertex v per entry of the flattened (R_j − I), metres
  Eigen::MatrixXd shapedirs;                           ///< (3V)×10: row 3v+c per unit beta, metres
  Eigen::MatrixXd j_regressor;                         ///< 16×V: joints = j_regressor · vertices
  std::array<int, kNumJoints> parents = kManoParents;  ///< must equal kManoParents
  Eigen::MatrixXd hands_components;                    ///< 45×45 PCA basis, one component per row (radians)
  Eigen::VectorXd hands_mean;                          ///< 45 mean articulation, axis-angle radians
};

/// Options applied when a model is built from arrays.
struct ManoModelOptions {
  /// Fingertip vertices (thumb, index, middle, ring, pinky) used as keypoints 16–20 in MANO
  /// order. Default: the smplx/HaMeR/WiLoR choice.
  std::array<int, 5> tip_vertices = kSmplxTipVertices;
  /// Template extents above this (m) mean the arrays are in millimetres: they are then
  /// scaled by 0.001 and the conversion is reported.
  double millimetre_extent_threshold_m = 2.0;
};

/// What was detected and changed while building or loading a model.
struct ManoModelReport {
  bool converted_from_millimetres = false;  ///< lengths were scaled by 0.001
  bool left_shapedirs_fixed = false;        ///< x-rows of the left shapedirs were negated
  std::vector<std::string> notes;           ///< one line per finding, for logs
};

/// Immutable MANO model: arrays plus derived data (float blend-shape matrices, sparse
/// skinning weights, the joint regressor applied to template and shape blend shapes).
/// Build once, share read-only between threads; per-thread state is ManoWorkspace.
class ManoModel {
 public:
  /// Validates `arrays` (shapes, finite values, the 16-joint tree, weight sums, tip ids,
  /// millimetre units) and derives the fast-path data. Errors: invalid_argument naming
  /// the array (field) and the expected shape or property.
  static Result<ManoModel> create(ManoArrays arrays, Side side, const ManoModelOptions& options = {},
                                  ManoModelReport* report = nullptr);

  Side side() const { return side_; }                             ///< which hand the model is
  const ManoArrays& arrays() const { return a_; }                 ///< the validated arrays, metres
  int num_vertices() const { return int(a_.v_template.rows()); }  ///< V (778 for MANO)
  int num_faces() const { return int(a_.faces.rows()); }          ///< F (1538 for MANO)
  /// Tip vertex ids (thumb, index, middle, ring, pinky) used for keypoints.
  const std::array<int, 5>& tip_vertices() const { return tips_; }
  /// Rest mesh (template, metres), e.g. to draw surface samples from.
  const geometry::TriangleMesh& template_mesh() const { return mesh_; }
  /// Joint positions of the rest pose for shape `betas`, metres (MANO joint order).
  Joints16 rest_joints(const Eigen::Matrix<double, kNumBetas, 1>& betas) const;

  // derived data used by the skinning and fitting code (read-only)
  const Eigen::MatrixXf& posedirs_f() const { return posedirs_f_; }      ///< (3V)×135 float
  const Eigen::MatrixXf& shapedirs_f() const { return shapedirs_f_; }    ///< (3V)×10 float
  const Eigen::VectorXf& v_template_f() const { return v_template_f_; }  ///< 3V float
  /// Sparse skinning weights: vertex v uses entries [weight_begin[v], weight_begin[v+1]).
  const std::vector<int32_t>& weight_begin() const { return w_begin_; }
  const std::vector<uint8_t>& weight_joint() const { return w_joint_; }
  const std::vector<float>& weight_value() const { return w_value_; }
  /// Joint with the largest skinning weight per vertex (ties to the lower index).
  const std::vector<uint8_t>& dominant_joint() const { return dominant_; }

 private:
  ManoModel() = default;
  Side side_ = Side::kRight;
  ManoArrays a_;
  std::array<int, 5> tips_{};
  geometry::TriangleMesh mesh_;
  Eigen::MatrixXf posedirs_f_, shapedirs_f_;
  Eigen::VectorXf v_template_f_;
  Eigen::Matrix<double, kNumJoints * 3, 1> j_template_;           // regressor · template
  Eigen::Matrix<double, kNumJoints * 3, kNumBetas> j_shapedirs_;  // regressor · shapedirs
  std::vector<int32_t> w_begin_;
  std::vector<uint8_t> w_joint_;
  std::vector<float> w_value_;
  std::vector<uint8_t> dominant_;
};

/// Checks the left-hand shapedirs defect of the official MANO_LEFT.pkl (vchoutas/smplx
/// issue 48): a correct left model has the x rows of shapedirs negated relative to the
/// right model. If sum |L.shapedirs_x − R.shapedirs_x| < 1 (the smplx criterion) the left
/// x rows are negated in place and true is returned. Errors: invalid_argument when the
/// shapes differ.
Result<bool> fix_left_shapedirs(ManoArrays* left, const ManoArrays& right);

}  // namespace gala::human
