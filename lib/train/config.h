// gala-train configuration: the YAML file's keys (docs/tools/gala-train.md), checked
// against schemas/train_config.schema.json, with every default spelled out here.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "pairs/sampler.h"

namespace gala::train {

/// One entry of data.datasets: a dataset of the mixture.
struct DatasetEntry {
  std::string path;   ///< as data.dataset
  double weight = 1;  ///< the entry's share of the pairs is weight / Σ weights
  /// The entry's own interval (keys it leaves out come from data.interval); none = data.interval.
  std::optional<pairs::IntervalRange> interval;
  /// Key of the entry's pair count in log.jsonl: `name`, else the path's last part (a
  /// trailing manifest.json or .gshard dropped). Unique within the list.
  std::string name;
};

/// The data section: where pairs come from and how they are prepared. Exactly one of
/// dataset, datasets and fixed_pairs is set.
struct DataConfig {
  std::string dataset;            ///< manifest, folder with manifest.json, or one .gshard
  std::vector<DatasetEntry> datasets;  ///< a mixture (data.datasets) instead of `dataset`
  std::string fixed_pairs;        ///< optional pair file (gala-pairs); cycled instead of sampling
  pairs::SamplerOptions sampler;  ///< seed is the run's seed; num_points defaults to 256 here
  int loader_threads = 1;
  int prefetch = 4;  ///< batches assembled ahead
};

/// The visual branch (model.visual): image tokens of the start and goal frames in the
/// shared transformer, N_I visual latent tokens, their own VQ codebook (learned, with
/// codebook and commitment losses) and an image decoder D_I(I_s, Q(Z_I)) → Î_g trained
/// with the mean squared pixel error (the L_I terms of Eq. 5).
struct VisualConfig {
  bool enabled = false;     ///< needs data.camera
  int width = 32;           ///< channels of the first CNN layer (the others use 2·width)
  std::string torchscript;  ///< optional frozen TorchScript encoder: (B, 3, S, S) RGB in [0, 1] → (B, T, C)
  int latent_tokens = 4;    ///< N_I
  int code_dim = 32;
  int codebook_size = 64;  ///< K_I
};

/// The model section (sizes of the reference latent-action model).
struct ModelConfig {
  bool point_clouds = true;  ///< false: the "GALA w/o PC" ablation (image pairs only; needs model.visual)
  int centroids = 32;        ///< local groups per cloud = cloud tokens
  int neighbours = 16;       ///< points per group (k nearest to the centroid)
  int encoder_width = 64;    ///< channels of the point MLP
  std::string torchscript;   ///< optional frozen TorchScript encoder: (B, N, 3) → (B, T, C)
  int dim = 64;              ///< transformer width
  int heads = 4;
  int layers = 2;
  int latent_tokens = 4;  ///< N_p
  int code_dim = 32;
  int codebook_size = 64;  ///< K_G
  double ema_decay = 0.99;
  double ema_epsilon = 1e-5;
  double commitment = 0.25;           ///< β
  double dead_code_threshold = 0.03;  ///< EMA count below which a code is restarted
  int restart_every = 25;             ///< steps between dead-code checks; 0 = never
  int decoder_width = 64;
  double lambda_geometric = 1.0;  ///< λ_G
  bool bidirectional = true;
  bool uemr = true;          ///< false: separate left/right latents, no pair augmentation, forward only
  int language_buckets = 0;  ///< hashed language embedding buckets; 0 = no language token
  VisualConfig visual;
};

struct OptimConfig {
  int64_t steps = 1000;
  int batch_size = 32;  ///< pairs per optimiser step
  /// micro-batches per optimiser step: each takes batch_size / grad_accumulation of the
  /// step's pairs; their gradients and codebook EMA statistics are summed and applied
  /// once, so the step equals one batch of batch_size up to float rounding
  int grad_accumulation = 1;
  /// "fp32", or "bf16": the forward pass under torch's autocast with bfloat16 (the point,
  /// decoder and image networks' matrix products and convolutions), while the transformer,
  /// every distance the model ranks or minimises (k-nearest neighbours, code choice,
  /// Chamfer, pixel error), the codebooks, the weights, their gradients and the optimiser
  /// stay float32
  std::string precision = "fp32";
  double learning_rate = 1e-3;
  double weight_decay = 0;
  /// "constant", or "cosine": from learning_rate down to min_learning_rate at `steps`
  /// (half a cosine period, after the warm-up)
  std::string lr_schedule = "constant";
  int64_t warmup_steps = 0;        ///< linear warm-up: step s < warmup_steps uses (s + 1) / warmup_steps of the rate
  double min_learning_rate = 0;    ///< the cosine schedule's final rate
  double grad_clip = 1.0;    ///< max gradient norm; 0 = off
  int log_every = 10;        ///< console line every this many steps (JSONL gets every step)
  int checkpoint_every = 0;  ///< steps; 0 = only at the end
};

/// The learning rate of step `step` (0-based: the step about to be taken) under the
/// warm-up and schedule of `c`. A resumed run recomputes it from the checkpoint's step.
double learning_rate_at(const OptimConfig& c, int64_t step);

struct TrainConfig {
  uint64_t seed = 1;
  std::string device = "cpu";  ///< cpu, cuda or auto
  int threads = 2;             ///< torch intra-op threads (fixed for reproducibility)
  std::string output;          ///< run folder: log.jsonl, checkpoints/
  DataConfig data;
  ModelConfig model;
  OptimConfig train;
  nlohmann::json source;  ///< the validated document as read (stored in checkpoints)
};

/// YAML text → JSON (scalars typed: quoted stays a string; true/false, null, integers,
/// floats recognised). Errors: invalid_argument with the YAML line.
Result<nlohmann::json> yaml_to_json(const std::string& yaml_text, const std::string& display_path);

/// One `KEY=VALUE` command-line setting (gala-train --set) merged into `patch`: KEY is a
/// dotted path of the configuration (`model.uemr`, `data.augment.scale`), VALUE a YAML
/// value typed as in the file (`false`, `0.5`, `[0.8, 1.2]`, `'text'`). Errors:
/// invalid_argument naming the setting (no `=`, an empty key or path segment, a bad
/// value). Unknown keys are left to validation, which names them.
Status merge_setting(const std::string& assignment, nlohmann::json* patch);

/// Validates against train_config.schema.json and fills a TrainConfig (defaults for
/// missing keys). Errors: invalid_argument naming the JSON path of the bad key
/// (ErrorContext::field) and what was expected.
Result<TrainConfig> config_from_json(const nlohmann::json& doc, const std::string& display_path);
/// Reads a YAML file; relative dataset/datasets[].path/fixed_pairs/output/torchscript
/// paths resolve against the file's folder. `overrides` (a JSON merge patch, e.g. from
/// command-line options, paths as given; null removes a key) is applied after that and
/// before validation.
Result<TrainConfig> load_config(const std::string& path, const nlohmann::json& overrides = nlohmann::json::object());

/// 16 hex digits of XXH64 over the dataset's manifest JSON ("" without a manifest).
std::string dataset_manifest_hash(const std::string& dataset_path);
/// What a checkpoint records of the data section's datasets: dataset_manifest_hash of
/// data.dataset; for data.datasets, 16 hex digits of XXH64 over the list of every entry's
/// manifest hash and weight, in order (so resume refuses another mixture); "" for
/// fixed pairs.
std::string data_manifest_hash(const DataConfig& data);

/// The pair sampler of the data section (data.dataset or data.datasets opened, each
/// entry with its weight and interval). Errors: the reader's for a dataset that does not
/// open (an entry's /data/datasets/<i>/path where the reader names no field), the
/// sampler's with their fields as JSON paths (/data/num_points, /data/datasets/1/interval);
/// invalid_argument for a configuration of fixed pairs.
Result<pairs::PairSampler> open_sampler(const DataConfig& data);

}  // namespace gala::train
