// Fine-grained motion probe (paper Sec. IV-A): with the latent-action model frozen, a
// small Eigen MLP predicts y = [Δp, ΔR, Δq_finger] of each start–goal pair from the start
// state and the frozen latents of latent-code sidecars; errors are measured on a held-out
// split of episodes and averaged over fixed seeds. docs/tools/gala-probe.md has the rules.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "eval/feature_source.h"
#include "pairs/latent_codes.h"
#include "shard/reader.h"

namespace gala::eval {

/// Default finger-joint rule: a state entry is a finger or gripper joint when this
/// ECMAScript regex (case-insensitive) is found in its name. It takes gripper positions
/// (DROID `gripper_position`), synthetic `*_flexion`, XHand joint names and the Fourier
/// hand's `*_hand.N` slice, and leaves out names ending in `_x`/`_y`/`_z` (MANO/EgoDex
/// finger keypoints are positions in metres, not joint angles).
inline constexpr const char* kDefaultFingerJoints =
    "^(?!.*_[xyz]$).*(gripper|flexion|finger|thumb|index|middle|mid_|ring|pinky|little|hand\\.[0-9]+$)";
/// A finger entry whose name contains "gripper" is a normalised gripper position in
/// [0, 1] (0 open, 1 closed), not an angle; it is scaled by this many radians per unit:
/// the closed angle of the Robotiq 2F-85 driver joint (embodiments/robotiq_2f85).
inline constexpr double kDefaultGripperRadPerUnit = 0.81;

enum class ProbeSplit : uint8_t { kTrain = 0, kValidation = 1, kTest = 2 };
const char* to_string(ProbeSplit split);

/// Split by episode: u = xxh64(episode id, seed) / 2^64; train when u < train, validation
/// when u < train + validation, else test. Stable: an episode's split depends only on
/// its id, the seed and the fractions, never on which other episodes are present.
struct SplitOptions {
  double train = 0.7;
  double validation = 0.15;
  uint64_t seed = 0;
};
ProbeSplit probe_split(std::string_view episode_id, const SplitOptions& options);

/// One latent-code sidecar and the frozen feature it gives each pair: the concatenation
/// of codebook[code] over its codes_per_frame codes, or one-hot vectors of the codes when
/// the description has no codebook.
struct LatentSource {
  std::string name;    ///< file path or a label, for messages and the report
  std::string branch;  ///< description.branch ("geometric", "visual"), or empty
  pairs::LatentCodes codes;
  bool one_hot = false;         ///< no description.codebook: one-hot of each code
  int code_dim = 0;             ///< D (codebook) or K (one-hot): values per code
  std::vector<float> codebook;  ///< K × D row-major post-quantisation vectors (empty when one-hot)
  int feature_dim() const { return codes.codes_per_frame * code_dim; }
  /// Writes the feature of codes `c` (codes_per_frame values in [0, K)) to `out`.
  void feature(const int32_t* c, float* out) const;
  /// Whether the row `c` of (episode, frame) has codes: true when every value is in
  /// [0, K), false when all are pairs::kNoCode (no pair there). Errors: data_loss for a
  /// code outside [0, K) or a row that mixes codes and kNoCode, naming episode, frame
  /// and file.
  Result<bool> row_has_codes(const int32_t* c, const std::string& episode, int frame) const;
};

/// Checks the description's `codebook` (K rows of D finite numbers, K = codebook_size,
/// D = `code_dim` when given) and `branch`. Errors: invalid_argument naming the field.
Result<LatentSource> make_latent_source(pairs::LatentCodes codes, std::string name);
/// Reads a sidecar (pairs::read_latent_codes) and makes its source.
Result<LatentSource> load_latent_source(const std::string& path);

struct ProbeInputOptions {
  bool use_state = true;                             ///< start-frame state (and side) in the input
  std::string finger_joints = kDefaultFingerJoints;  ///< regex over state names, see above
  double gripper_rad_per_unit = kDefaultGripperRadPerUnit;
  /// Frames from start to goal. 0: taken from the code sidecars or a dense feature file
  /// (description.horizon); required without them, and must equal theirs when both are
  /// given.
  int horizon = 0;
  SplitOptions split;
};

/// A named slice of the input vector.
struct FeatureBlock {
  std::string name;  ///< "state", "embodiment", "side", or the sidecar's branch/name (a feature file's branch/method/name)
  int offset = 0, size = 0;
  std::string detail;  ///< e.g. "4 codes × 32-d codebook" or "4 codes one-hot (no codebook)"
};

/// Finger-joint entries of one state layout (state_names of an embodiment).
struct FingerJoints {
  std::string embodiment;
  std::vector<std::string> names[2];  ///< per side (0 left, 1 right), state order
  std::vector<int> index[2];          ///< state index of each
  std::vector<double> scale[2];       ///< radians per state unit (1, or the gripper scale)
};

/// One example per (pair, side): a pair (s, s + horizon) of an episode gives an example
/// for each side valid at both ends. Arrays are row-major, one row per example.
struct ProbeExamples {
  int horizon = 0;
  int input_dim = 0;
  int finger_slots = 0;  ///< most finger joints of any side: width of dq
  std::vector<FeatureBlock> blocks;
  std::vector<float> inputs;     ///< n × input_dim, raw (standardised later on train statistics)
  std::vector<double> dp;        ///< n × 3: R_s^T (p_g − p_s), metres, start wrist frame
  std::vector<double> dR;        ///< n × 9 row-major: R_s^T R_g
  std::vector<double> dq;        ///< n × finger_slots: q(g) − q(s), radians (0 past the side's joints)
  std::vector<uint8_t> dq_mask;  ///< n × finger_slots: 1 where the side has that joint
  std::vector<int64_t> episode;  ///< dataset ordinal
  std::vector<int> start;        ///< start frame s
  std::vector<int> side;         ///< 0 left, 1 right
  std::vector<ProbeSplit> split;
  std::vector<std::string> episode_ids;     ///< by dataset ordinal
  std::vector<ProbeSplit> episode_split;    ///< by dataset ordinal
  std::vector<FingerJoints> finger_joints;  ///< one per distinct state layout
  int64_t pairs_considered = 0;             ///< start frames with s + horizon inside the episode
  int64_t pairs_no_side = 0;                ///< skipped: no side valid at both ends
  int64_t pairs_no_code = 0;                ///< skipped: a sidecar has no code for the row (-1)
  double build_seconds = 0;

  int64_t size() const { return int64_t(start.size()); }
  int64_t count(ProbeSplit s) const;
  int64_t episodes_in(ProbeSplit s) const;
};

/// Builds the examples. Sidecar episodes are matched to dataset episodes by id; every
/// dataset episode must be in every sidecar with the same frame count, and all sidecars
/// (and the dense feature files, description.horizon) must share one horizon. Each
/// feature file adds its row (episode, s, s + H) to the input of every example of that
/// pair, after the code blocks. Errors name the file, the episode and the field; a pair
/// that a feature file has no row for is a not_found naming the file, episode, start and
/// goal.
Result<ProbeExamples> build_probe_examples(const shard::Dataset& dataset, const std::vector<LatentSource>& sources,
                                           const ProbeInputOptions& options,
                                           const std::vector<FeatureSource>& features = {});

/// A multilayer perceptron with two ReLU hidden layers (inputs → h → h → outputs), float32.
class Mlp {
 public:
  Mlp() = default;
  /// He-uniform weights, zero biases, drawn from Rng(seed, "probe-mlp", -1, -1, kModelInit).
  Mlp(int inputs, int hidden, int outputs, uint64_t seed);
  /// One row per example.
  Eigen::MatrixXf predict(const Eigen::MatrixXf& x) const;
  int inputs() const { return int(w[0].rows()); }
  int outputs() const { return int(w[2].cols()); }

  Eigen::MatrixXf w[3];     ///< layer weights, in × out
  Eigen::RowVectorXf b[3];  ///< layer biases
};

struct MlpOptions {
  int hidden = 256;  ///< width of both hidden layers
  int epochs = 200;  ///< most passes over the training split
  int batch_size = 256;
  double learning_rate = 1e-3;  ///< Adam (β1 0.9, β2 0.999, ε 1e-8)
  double weight_decay = 0;      ///< decoupled (AdamW-style), per step
  int patience = 20;            ///< stop after this many epochs without a better validation loss
};

/// What a fit did.
struct MlpFit {
  int epochs_run = 0;
  int best_epoch = 0;  ///< 1-based epoch whose weights are kept (lowest validation loss)
  double best_validation_loss = 0;
  double final_train_loss = 0;
};

/// Masked mean squared error: Σ m (ŷ − y)² / Σ m (0 when the mask is empty).
double masked_mse(const Eigen::MatrixXf& predicted, const Eigen::MatrixXf& y, const Eigen::MatrixXf& mask);

/// Fits `mlp` to y with the masked squared error (mask 1 = counted, same shape as y),
/// Adam on mini-batches in an order drawn from Rng(seed, "probe-batches", epoch, -1,
/// kShuffle); keeps the weights of the best validation epoch (the last epoch when the
/// validation set is empty). Deterministic given the seed.
MlpFit fit_mlp(Mlp* mlp, const Eigen::MatrixXf& x_train, const Eigen::MatrixXf& y_train, const Eigen::MatrixXf& m_train,
               const Eigen::MatrixXf& x_val, const Eigen::MatrixXf& y_val, const Eigen::MatrixXf& m_val,
               const MlpOptions& options, uint64_t seed);

/// Rotation from a 6D vector (two columns, Gram–Schmidt); identity when degenerate.
Eigen::Matrix3d rotation_from_6d(const double* six);

/// Mean errors over one split.
struct ProbeScores {
  double position_cm = 0;   ///< mean over examples
  double rotation_deg = 0;  ///< mean over examples
  double finger_deg = 0;    ///< mean over examples that have finger joints (per example: mean over its joints)
  int64_t examples = 0;
  int64_t finger_examples = 0;
  nlohmann::json to_json() const;
};

struct ProbeSeedResult {
  uint64_t seed = 0;
  ProbeScores test, validation;
  MlpFit fit;
  double train_seconds = 0;
};

struct ProbeReport {
  std::vector<ProbeSeedResult> seeds;
  ProbeScores mean;      ///< test scores averaged over seeds
  ProbeScores stddev;    ///< their population standard deviation over seeds
  ProbeScores baseline;  ///< test scores of predicting the training mean (no input)
  MlpOptions mlp;
  int horizon = 0, input_dim = 0, finger_slots = 0;
  std::vector<FeatureBlock> blocks;
  std::vector<FingerJoints> finger_joints;
  int64_t examples[3] = {0, 0, 0}, episodes[3] = {0, 0, 0};  ///< by ProbeSplit
  int64_t pairs_no_side = 0, pairs_no_code = 0;
  double build_seconds = 0, train_seconds = 0;
  nlohmann::json to_json() const;
  /// The seeds' test errors, their mean ± std and the baseline, as a table.
  std::string to_text() const;
};

/// Standardises inputs and targets with training-split statistics, fits the MLP (output:
/// Δp 3, ΔR as 6D, Δq finger_slots) and scores validation and test. Errors: empty train
/// or test split (invalid_argument with the counts).
Result<ProbeSeedResult> train_probe(const ProbeExamples& examples, const MlpOptions& options, uint64_t seed);
/// train_probe for each seed, averaged. The seeds train concurrently on up to `threads`
/// threads (<= 0: gala::default_threads()); each seed's result does not depend on the
/// thread count. `on_seed` (optional) is called once per seed as it finishes, one call
/// at a time; the report lists the seeds in the given order.
Result<ProbeReport> run_probe(const ProbeExamples& examples, const MlpOptions& options,
                              const std::vector<uint64_t>& seeds,
                              const std::function<void(const ProbeSeedResult&)>& on_seed = {}, int threads = 0);

}  // namespace gala::eval
