// The reference trainer (gala-train) and the trained model's code export (gala-encode):
// torch-free interface; the libtorch work lives in trainer.cpp and model.cpp.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/status.h"
#include "pairs/sampler.h"
#include "train/config.h"
#include "train/distributed.h"

namespace gala::train {

/// Process-wide: makes glibc keep large freed blocks (the per-step distance tensors)
/// instead of unmapping them, which otherwise costs about a third of a training step in
/// page faults. gala-train, gala-encode and the benchmark call it at start.
void tune_allocator_for_training();

/// What one optimisation step did.
struct StepStats {
  int64_t step = 0;            ///< steps done after this one
  double loss = 0;             ///< L_LAM (Eq. 6)
  double rec_forward = 0;      ///< L_G-rec forward (masked squared Chamfer, normalised units²)
  double rec_backward = 0;     ///< L_G-rec backward (0 without bidirectional training)
  double commitment = 0;       ///< L_G-commit (mean squared distance to the chosen code)
  double perplexity = 0;       ///< exp(entropy) of the batch's code histogram
  double usage = 0;            ///< share of the codebook used in this batch
  int codes_used = 0;          ///< distinct codes in this batch
  int dead_restarts = 0;       ///< codes restarted at this step
  int64_t total_restarts = 0;  ///< since step 0
  double learning_rate = 0;    ///< the rate this step used (train.lr_schedule, warm-up)
  double grad_norm = 0;        ///< L2 norm of the step's (accumulated) gradient before train.grad_clip
  // the visual branch (all 0 when it is off; JSONL carries them only when it is on)
  bool visual = false;
  double image_rec_forward = 0;  ///< L_I-rec forward (mean squared pixel error, RGB in [0, 1])
  double image_rec_backward = 0;
  double visual_commitment = 0;     ///< L_I-commit
  double visual_codebook_loss = 0;  ///< L_I-codebook
  double visual_perplexity = 0;
  double visual_usage = 0;
  int visual_codes_used = 0;
  int visual_dead_restarts = 0;
  bool point_clouds = true;  ///< false: the geometric entries above are 0 and left out of JSONL
  double step_s = 0;         ///< wall time of the step, data included
  double data_wait_s = 0;    ///< of which waiting for the batch
  double comm_s = 0;         ///< of which in collectives with the other ranks, waits for them included (0 in one process)
  int batch_size = 0;
  /// The step's pairs per embodiment (the episode header's name), when they are sampled
  /// from data.dataset or data.datasets; each map sums to batch_size.
  std::map<std::string, int> embodiments;
  /// The step's pairs per data.datasets entry (by its name); empty without a mixture.
  std::map<std::string, int> datasets;
  nlohmann::json to_json() const;
};

/// Trainer state: data pipeline, model, optimiser, step counter.
class Trainer {
 public:
  /// Builds the data pipeline and the model from `config`; sets torch's thread count,
  /// seed and deterministic mode. With a `distributed` world of W > 1 processes it joins
  /// the job (docs/distributed.md): this rank reads pairs [r·B/W, (r+1)·B/W) of every
  /// step's B, gradients are averaged and codebook statistics summed over the ranks, so
  /// the run follows the one-process run with batch B (up to float rounding), and only
  /// rank 0 writes. Errors: invalid_argument (config, dataset, a batch not divisible by
  /// W × grad_accumulation, ranks that disagree on configuration, data or weights),
  /// unsupported (device cuda without CUDA), io_error (the rendezvous failed).
  static Result<std::unique_ptr<Trainer>> create(const TrainConfig& config,
                                                 const DistributedOptions& distributed = {});
  ~Trainer();

  /// Restores weights, codebook, optimiser state and step from a checkpoint written by
  /// save_checkpoint; the data stream continues at the checkpoint's step. Errors:
  /// invalid_argument when the model section or the dataset manifest hash differs.
  Status resume(const std::string& checkpoint_path);
  /// One optimisation step on the next batch (train.batch_size pairs, in
  /// train.grad_accumulation micro-batches whose gradients and codebook statistics are
  /// summed before the one update; the statistics describe the whole step).
  Result<StepStats> step();
  /// Weights + codebook + optimiser + step + config + dataset manifest hash, atomically.
  Status save_checkpoint(const std::string& path) const;
  int64_t steps_done() const;
  const TrainConfig& config() const;
  /// Trainable parameter count.
  int64_t num_parameters() const;
  /// Every parameter and buffer of the model (weights, codebooks, their EMA counts and
  /// sums) by its libtorch name, as floats, in the module's order: for tests and inspection.
  std::vector<std::pair<std::string, std::vector<float>>> model_state() const;

  /// Runs until config.train.steps: console line every log_every steps, one JSONL line
  /// per step to `<output>/log.jsonl` (on resume: lines after the resumed step dropped, then appended), checkpoints to
  /// `<output>/checkpoints/step-NNNNNNNN.pt` every checkpoint_every and `final.pt`. In a
  /// data-parallel run only rank 0 writes and logs; every rank returns after final.pt exists.
  Status run(bool quiet = false);

 private:
  Trainer();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// What a checkpoint says about itself (read without building the model).
struct CheckpointInfo {
  int64_t step = 0;
  int num_points = 0;
  int image_size = 0;  ///< 0 without the visual branch
  std::string manifest_hash;
  nlohmann::json config;  ///< the validated configuration document
};
Result<CheckpointInfo> read_checkpoint_info(const std::string& path);

/// Codes of a batch of pairs, row-major per pair; a branch the model lacks is empty.
struct PairCodes {
  std::vector<int32_t> geometric;  ///< batch.size × codes_per_pair()
  std::vector<int32_t> visual;     ///< batch.size × visual_codes_per_pair()
};

/// A trained model in inference mode: geometric (and visual) latent codes of pairs.
class LatentEncoder {
 public:
  /// Errors: not_found, data_loss for a file that is not a gala checkpoint.
  static Result<std::unique_ptr<LatentEncoder>> load(const std::string& checkpoint_path, int threads = 2);
  ~LatentEncoder();
  bool has_geometric() const;
  bool has_visual() const;
  /// Geometric codes per pair: N_p with UEMR, 2·N_p (left then right) without.
  int codes_per_pair() const;
  int codebook_size() const;
  /// Visual codes per pair (N_I; 0 without the visual branch).
  int visual_codes_per_pair() const;
  int visual_codebook_size() const;
  /// The post-quantisation vectors, row k = code k (K × code_dim, row-major).
  std::vector<float> codebook() const;
  std::vector<float> visual_codebook() const;
  int num_points() const;
  /// Side of the model's input images (0 without the visual branch).
  int image_size() const;
  const TrainConfig& config() const;
  const CheckpointInfo& info() const;
  /// Codes of every pair of `batch`. Errors: invalid_argument when the batch's point
  /// count or image size differs from the model's.
  Result<PairCodes> encode(const pairs::PairBatch& batch) const;

 private:
  LatentEncoder();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct EncodeOptions {
  int horizon = 15;    ///< goal = start + horizon frames
  std::string output;  ///< sidecar path; "" = <dataset folder>/latent-codes-h<H>.glc
  int batch_size = 64;
  int threads = 2;
  /// Camera stream of the visual branch; "" = the one the model was trained with
  /// (needed when it was trained from a pair file, whose configuration names none).
  std::string camera;
  bool quiet = false;
  /// Annotated transitions (JSON Lines with `episode`, `start`, `goal`; docs/formats/annotations.md):
  /// when set, encode exactly those pairs, of any span, into feature files instead of sidecars
  std::string annotations;
};

/// Runs `checkpoint` over every episode and start frame of `dataset` (normalised pairs,
/// no augmentation, start frame s, goal s + horizon) and writes the sidecar file(s)
/// (docs/formats/latent-codes.md): the geometric codes at `output` (or the default), and
/// with a visual branch the visual codes beside it (`.glc` → `.visual.glc`). Returns the
/// paths written, geometric first (an image-only model writes only the visual file).
Result<std::vector<std::string>> encode_dataset(const std::string& checkpoint, const std::string& dataset,
                                                const EncodeOptions& options);

/// Runs `checkpoint` over the annotated transitions (options.annotations: each line's
/// `episode`, `start` and `goal`, any span; a line without `goal` uses start + horizon)
/// and writes one feature file per branch (docs/formats/features.md), one row per distinct
/// (episode, start, goal) in first-seen order: the post-quantisation latent, the codebook
/// rows of the pair's codes concatenated (the feature gala-retrieval uses for codes). The
/// geometric file at `output` (default <dataset folder>/<annotations stem>.glf), the visual
/// one beside it (`.glf` → `.visual.glf`). Errors name the annotation file and line: an
/// unknown episode, a frame outside it, goal ≤ start, no hand valid at both ends.
Result<std::vector<std::string>> encode_transitions(const std::string& checkpoint, const std::string& dataset,
                                                    const EncodeOptions& options);

/// The visual sidecar beside a geometric one: `x.glc` → `x.visual.glc` (else `+ ".visual.glc"`).
std::string visual_codes_path(const std::string& geometric_path);

}  // namespace gala::train
