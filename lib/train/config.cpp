// YAML → JSON, schema check and defaults for the gala-train configuration.
#include "train/config.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <numbers>

#include <fmt/format.h>

#include "core/file.h"
#include "core/hash.h"
#include "core/json_schema.h"
#include "core/yaml.h"
#include "shard/reader.h"

namespace gala::train {
namespace {

using nlohmann::json;

template <typename T>
T get(const json& j, const char* key, T fallback) {
  return j.contains(key) && !j[key].is_null() ? j[key].get<T>() : fallback;
}

// the schema's verdict: the first three specific violations, the first one's path as the field
Status check_schema(const json& doc, const std::string& display_path) {
  GALA_ASSIGN_OR_RETURN(auto violations, validate_json(doc, "train_config.schema.json"));
  if (violations.empty()) return Status::ok();
  violations = specific_violations(std::move(violations));
  std::string msg = "invalid training configuration: ";
  for (size_t i = 0; i < std::min<size_t>(violations.size(), 3); ++i) {
    if (i) msg += "; ";
    msg += (violations[i].json_path.empty() ? "/" : violations[i].json_path) + ": " +
           schema_message(violations[i].message);
  }
  return invalid_argument(msg, ErrorContext{.path = display_path, .field = violations[0].json_path});
}

// data.augment: the pair augmentation of the sampler
void read_augment(const json& a, pairs::SamplerOptions& s) {
  s.augment = get<bool>(a, "enabled", s.augment);
  if (a.contains("scale")) {
    s.augment_ranges.scale_min = a["scale"][0].get<double>();
    s.augment_ranges.scale_max = a["scale"][1].get<double>();
  }
  s.augment_ranges.max_rotation_rad =
      get<double>(a, "max_rotation_deg", s.augment_ranges.max_rotation_rad * 180 / std::numbers::pi) *
      std::numbers::pi / 180;
  if (a.contains("translation")) {
    for (int k = 0; k < 3; ++k) s.augment_ranges.translation_max[k] = a["translation"][size_t(k)].get<double>();
  }
  s.shared_augmentation = get<bool>(a, "shared", s.shared_augmentation);
}

// an interval mapping; the keys it leaves out keep `fallback`'s values
pairs::IntervalRange read_interval(const json& iv, pairs::IntervalRange fallback) {
  pairs::IntervalRange r = fallback;
  if (iv.contains("unit"))
    r.unit = iv["unit"].get<std::string>() == "seconds" ? pairs::IntervalUnit::kSeconds : pairs::IntervalUnit::kFrames;
  r.min = get<double>(iv, "min", r.min);
  r.max = get<double>(iv, "max", r.max);
  return r;
}

// the default log name of a data.datasets entry: the path's last part, without a
// trailing manifest.json or .gshard ("robots/grasp/manifest.json" -> "grasp")
std::string entry_name(const std::string& path) {
  std::filesystem::path p = std::filesystem::path(path).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // a trailing slash
  if (p.filename() == "manifest.json") p = p.parent_path();
  if (p.extension() == ".gshard") return p.stem().string();
  return p.filename().string();
}

// the data section; the sampler draws from the run's seed
DataConfig read_data(const json& d, uint64_t seed) {
  DataConfig dc;
  dc.dataset = get<std::string>(d, "dataset", "");
  dc.fixed_pairs = get<std::string>(d, "fixed_pairs", "");
  dc.loader_threads = get<int>(d, "loader_threads", dc.loader_threads);
  dc.prefetch = get<int>(d, "prefetch", dc.prefetch);
  pairs::SamplerOptions& s = dc.sampler;
  s.seed = seed;
  s.num_points = 256;
  if (d.contains("interval")) s.interval = read_interval(d["interval"], s.interval);
  if (d.contains("datasets")) {
    for (const json& e : d["datasets"]) {
      DatasetEntry entry;
      entry.path = e["path"].get<std::string>();
      entry.weight = get<double>(e, "weight", entry.weight);
      if (e.contains("interval")) entry.interval = read_interval(e["interval"], s.interval);
      entry.name = get<std::string>(e, "name", entry_name(entry.path));
      dc.datasets.push_back(std::move(entry));
    }
  }
  s.num_points = get<int>(d, "num_points", s.num_points);
  s.normalization = get<std::string>(d, "normalization", "per_hand") == "both_hands"
                        ? pairs::NormalizationScope::kBothHands
                        : pairs::NormalizationScope::kPerHand;
  s.normalize.centre = get<std::string>(d, "centre", "centroid") == "bounding_box" ? geometry::PairCentre::kBoundingBox
                                                                                   : geometry::PairCentre::kCentroid;
  if (d.contains("augment")) read_augment(d["augment"], s);
  s.reverse_probability = get<double>(d, "reverse_probability", s.reverse_probability);
  s.duplicate_single_arm = get<bool>(d, "duplicate_single_arm", s.duplicate_single_arm);
  s.pairs_per_epoch = get<int64_t>(d, "pairs_per_epoch", s.pairs_per_epoch);
  s.camera = get<std::string>(d, "camera", s.camera);
  s.image_size = get<int>(d, "image_size", s.image_size);
  s.episode_cache_bytes = size_t(get<int64_t>(d, "episode_cache_mib", int64_t(s.episode_cache_bytes >> 20))) << 20;
  return dc;
}

// model.visual: the image branch
VisualConfig read_visual(const json& v) {
  VisualConfig vc;
  vc.enabled = get<bool>(v, "enabled", vc.enabled);
  vc.width = get<int>(v, "width", vc.width);
  vc.torchscript = get<std::string>(v, "torchscript", vc.torchscript);
  vc.latent_tokens = get<int>(v, "latent_tokens", vc.latent_tokens);
  vc.code_dim = get<int>(v, "code_dim", vc.code_dim);
  vc.codebook_size = get<int>(v, "codebook_size", vc.codebook_size);
  return vc;
}

// the model section
ModelConfig read_model(const json& m) {
  ModelConfig mc;
  if (m.contains("encoder")) {
    const json& e = m["encoder"];
    mc.centroids = get<int>(e, "centroids", mc.centroids);
    mc.neighbours = get<int>(e, "neighbours", mc.neighbours);
    mc.encoder_width = get<int>(e, "width", mc.encoder_width);
    mc.torchscript = get<std::string>(e, "torchscript", mc.torchscript);
  }
  mc.dim = get<int>(m, "dim", mc.dim);
  mc.heads = get<int>(m, "heads", mc.heads);
  mc.layers = get<int>(m, "layers", mc.layers);
  mc.latent_tokens = get<int>(m, "latent_tokens", mc.latent_tokens);
  mc.code_dim = get<int>(m, "code_dim", mc.code_dim);
  mc.codebook_size = get<int>(m, "codebook_size", mc.codebook_size);
  mc.ema_decay = get<double>(m, "ema_decay", mc.ema_decay);
  mc.ema_epsilon = get<double>(m, "ema_epsilon", mc.ema_epsilon);
  mc.commitment = get<double>(m, "commitment", mc.commitment);
  mc.dead_code_threshold = get<double>(m, "dead_code_threshold", mc.dead_code_threshold);
  mc.restart_every = get<int>(m, "restart_every", mc.restart_every);
  mc.decoder_width = get<int>(m, "decoder_width", mc.decoder_width);
  mc.lambda_geometric = get<double>(m, "lambda_geometric", mc.lambda_geometric);
  mc.bidirectional = get<bool>(m, "bidirectional", mc.bidirectional);
  mc.uemr = get<bool>(m, "uemr", mc.uemr);
  mc.language_buckets = get<int>(m, "language_buckets", mc.language_buckets);
  mc.point_clouds = get<bool>(m, "point_clouds", mc.point_clouds);
  if (m.contains("visual")) mc.visual = read_visual(m["visual"]);
  return mc;
}

// rules between the model and the data sections; the ablations switch off what they drop
Status reconcile_model_and_data(ModelConfig& mc, DataConfig& dc, const std::string& display_path) {
  pairs::SamplerOptions& s = dc.sampler;
  if (!mc.point_clouds && !mc.visual.enabled)
    return invalid_argument("model.point_clouds false (the image-only ablation) needs model.visual.enabled",
                            ErrorContext{.path = display_path, .field = "/model/point_clouds"});
  if (mc.visual.enabled && s.camera.empty() && dc.fixed_pairs.empty())
    return invalid_argument("model.visual.enabled needs data.camera (the camera stream of the image pairs)",
                            ErrorContext{.path = display_path, .field = "/data/camera"});
  if (!mc.visual.enabled) s.camera.clear();  // no images decoded for a model that ignores them
  if (mc.dim % mc.heads != 0)
    return invalid_argument(
        "model.dim " + std::to_string(mc.dim) + " is not a multiple of model.heads " + std::to_string(mc.heads),
        ErrorContext{.path = display_path, .field = "/model/heads"});
  if (!mc.uemr) {
    // the paper's "no UEMR" ablation switches off all three designs
    s.augment = false;
    mc.bidirectional = false;
  }
  return Status::ok();
}

// exactly one of data.dataset, data.datasets and data.fixed_pairs; the mixture's log
// names are unique
Status check_data_source(const DataConfig& d, const std::string& display_path) {
  const int sources = int(!d.dataset.empty()) + int(!d.datasets.empty()) + int(!d.fixed_pairs.empty());
  if (sources == 0)
    return invalid_argument("configuration needs data.dataset, data.datasets or data.fixed_pairs",
                            ErrorContext{.path = display_path, .field = "/data/dataset"});
  if (sources > 1) {
    // the field named is the second of those given, in the order dataset, datasets, fixed_pairs
    const std::string second = !d.dataset.empty() && !d.datasets.empty() ? "/data/datasets" : "/data/fixed_pairs";
    return invalid_argument("data.dataset, data.datasets and data.fixed_pairs exclude each other: give one",
                            ErrorContext{.path = display_path, .field = second});
  }
  for (size_t i = 0; i < d.datasets.size(); ++i) {
    const std::string& name = d.datasets[i].name;
    const std::string field = fmt::format("/data/datasets/{}/name", i);
    if (name.empty())
      return invalid_argument("dataset entry " + std::to_string(i) + " has no name to log its pairs under (set name)",
                              ErrorContext{.path = display_path, .field = field});
    for (size_t j = 0; j < i; ++j) {
      if (d.datasets[j].name == name)
        return invalid_argument(fmt::format("datasets {} and {} are both named '{}' (the key of their pair counts in "
                                            "log.jsonl): set a distinct name",
                                            j, i, name),
                                ErrorContext{.path = display_path, .field = field});
    }
  }
  return Status::ok();
}

// the train section (the optimiser)
OptimConfig read_optim(const json& t) {
  OptimConfig oc;
  oc.steps = get<int64_t>(t, "steps", oc.steps);
  oc.batch_size = get<int>(t, "batch_size", oc.batch_size);
  oc.grad_accumulation = get<int>(t, "grad_accumulation", oc.grad_accumulation);
  oc.learning_rate = get<double>(t, "learning_rate", oc.learning_rate);
  oc.weight_decay = get<double>(t, "weight_decay", oc.weight_decay);
  oc.lr_schedule = get<std::string>(t, "lr_schedule", oc.lr_schedule);
  oc.precision = get<std::string>(t, "precision", oc.precision);
  oc.warmup_steps = get<int64_t>(t, "warmup_steps", oc.warmup_steps);
  oc.min_learning_rate = get<double>(t, "min_learning_rate", oc.min_learning_rate);
  oc.grad_clip = get<double>(t, "grad_clip", oc.grad_clip);
  oc.log_every = get<int>(t, "log_every", oc.log_every);
  oc.checkpoint_every = get<int>(t, "checkpoint_every", oc.checkpoint_every);
  return oc;
}

}  // namespace

double learning_rate_at(const OptimConfig& c, int64_t step) {
  if (step < c.warmup_steps) return c.learning_rate * double(step + 1) / double(c.warmup_steps);
  if (c.lr_schedule != "cosine" || c.steps <= c.warmup_steps) return c.learning_rate;
  const double progress = std::min(1.0, double(step - c.warmup_steps) / double(c.steps - c.warmup_steps));
  return c.min_learning_rate + 0.5 * (c.learning_rate - c.min_learning_rate) * (1 + std::cos(std::numbers::pi * progress));
}

Result<json> yaml_to_json(const std::string& text, const std::string& display_path) {
  GALA_ASSIGN_OR_RETURN(YamlJson yaml, parse_yaml(text, "configuration", ErrorContext{.path = display_path}));
  if (!yaml.doc.is_object() && !yaml.doc.is_null())
    return invalid_argument("configuration must be a YAML mapping", ErrorContext{.path = display_path});
  return yaml.doc.is_null() ? json::object() : std::move(yaml.doc);
}

Result<TrainConfig> config_from_json(const json& doc, const std::string& display_path) {
  GALA_RETURN_IF_ERROR(check_schema(doc, display_path));
  TrainConfig c;
  c.source = doc;
  c.seed = get<uint64_t>(doc, "seed", c.seed);
  c.device = get<std::string>(doc, "device", c.device);
  c.threads = get<int>(doc, "threads", c.threads);
  c.output = get<std::string>(doc, "output", c.output);
  c.data = read_data(doc.value("data", json::object()), c.seed);
  c.model = read_model(doc.value("model", json::object()));
  GALA_RETURN_IF_ERROR(reconcile_model_and_data(c.model, c.data, display_path));
  c.train = read_optim(doc.value("train", json::object()));
  if (c.train.min_learning_rate > c.train.learning_rate)
    return invalid_argument(fmt::format("train.min_learning_rate {} is above train.learning_rate {}",
                                        c.train.min_learning_rate, c.train.learning_rate),
                            ErrorContext{.path = display_path, .field = "/train/min_learning_rate"});
  if (c.train.batch_size % c.train.grad_accumulation != 0)
    return invalid_argument(fmt::format("train.batch_size {} is not divisible by train.grad_accumulation {} (the "
                                        "micro-batches of a step have equal size)",
                                        c.train.batch_size, c.train.grad_accumulation),
                            ErrorContext{.path = display_path, .field = "/train/grad_accumulation"});
  GALA_RETURN_IF_ERROR(check_data_source(c.data, display_path));
  return c;
}

Status merge_setting(const std::string& assignment, json* patch) {
  const size_t eq = assignment.find('=');
  const ErrorContext where{.field = assignment};
  if (eq == std::string::npos || eq == 0)
    return invalid_argument("a setting is KEY=VALUE, e.g. model.uemr=false", where);
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  if (value.empty()) return invalid_argument("a setting needs a value after '='", where);
  if (value.find('\n') != std::string::npos) return invalid_argument("a setting's value is one line", where);
  GALA_ASSIGN_OR_RETURN(const json parsed, yaml_to_json("value: " + value, "--set " + assignment));
  json* node = patch;
  size_t begin = 0;
  while (true) {
    const size_t dot = key.find('.', begin);
    const std::string part = key.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin);
    if (part.empty()) return invalid_argument("a setting's key has an empty part", where);
    if (!node->is_object()) *node = json::object();
    if (dot == std::string::npos) {
      (*node)[part] = parsed.at("value");
      return Status::ok();
    }
    node = &(*node)[part];
    begin = dot + 1;
  }
}

Result<TrainConfig> load_config(const std::string& path, const json& overrides) {
  GALA_ASSIGN_OR_RETURN(const std::string text, read_file(path));
  GALA_ASSIGN_OR_RETURN(json doc, yaml_to_json(text, path));
  // relative paths resolve against the configuration's folder
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  const auto resolve = [&](json& parent, const char* key) {
    if (parent.is_object() && parent.contains(key) && parent[key].is_string()) {
      const std::filesystem::path p = parent[key].get<std::string>();
      if (!p.empty() && p.is_relative()) parent[key] = (base / p).lexically_normal().string();
    }
  };
  if (doc.is_object()) {
    resolve(doc, "output");
    if (doc.contains("data")) {
      resolve(doc["data"], "dataset");
      resolve(doc["data"], "fixed_pairs");
      if (doc["data"].is_object() && doc["data"].contains("datasets") && doc["data"]["datasets"].is_array())
        for (json& entry : doc["data"]["datasets"]) resolve(entry, "path");
    }
    if (doc.contains("model") && doc["model"].is_object()) {
      for (const char* branch : {"encoder", "visual"})
        if (doc["model"].contains(branch)) resolve(doc["model"][branch], "torchscript");
    }
  }
  if (doc.is_object() && overrides.is_object() && !overrides.empty()) doc.merge_patch(overrides);
  return config_from_json(doc, path);
}

std::string dataset_manifest_hash(const std::string& dataset_path) {
  if (dataset_path.empty()) return "";
  auto ds = shard::Dataset::open(dataset_path, {.verify_checksums = false});
  if (!ds.is_ok() || !ds->manifest()) return "";
  return hex64(xxh64(ds->manifest()->to_json().dump()));
}

std::string data_manifest_hash(const DataConfig& data) {
  if (data.datasets.empty()) return dataset_manifest_hash(data.dataset);
  // weights belong to the mixture: another weight is another pair stream
  json list = json::array();
  for (const DatasetEntry& e : data.datasets)
    list.push_back({{"manifest_hash", dataset_manifest_hash(e.path)}, {"weight", e.weight}});
  return hex64(xxh64(list.dump()));
}

Result<pairs::PairSampler> open_sampler(const DataConfig& data) {
  // the sampler names its keys as the data section's ("num_points", "datasets/1/weight"):
  // they become JSON paths of the configuration
  const auto in_config = [](Status s) {
    if (!s.where().field.empty() && s.where().field[0] != '/') {
      ErrorContext w = s.where();
      w.field = "/data/" + w.field;
      s = Status(s.code(), s.message(), w);
    }
    return s;
  };
  if (data.datasets.empty() && data.dataset.empty())
    return invalid_argument("the data section samples no dataset (data.fixed_pairs is cycled as it is)",
                            ErrorContext{.field = "/data/dataset"});
  if (data.datasets.empty()) {
    GALA_ASSIGN_OR_RETURN(shard::Dataset ds, shard::Dataset::open(data.dataset));
    auto sampler = pairs::PairSampler::create(ds, data.sampler);
    if (!sampler.is_ok()) return in_config(sampler.status());
    return sampler;
  }
  std::vector<pairs::SamplerSource> sources;
  for (size_t i = 0; i < data.datasets.size(); ++i) {
    const DatasetEntry& e = data.datasets[i];
    auto ds = shard::Dataset::open(e.path);
    if (!ds.is_ok()) {
      // the reader names the file; the entry is named where the reader names no field
      if (!ds.status().where().field.empty()) return ds.status();
      ErrorContext w = ds.status().where();
      w.field = fmt::format("/data/datasets/{}/path", i);
      return Status(ds.status().code(), ds.status().message(), w);
    }
    sources.push_back({.dataset = std::move(ds).value(), .weight = e.weight, .interval = e.interval});
  }
  auto sampler = pairs::PairSampler::create(std::move(sources), data.sampler);
  if (!sampler.is_ok()) return in_config(sampler.status());
  return sampler;
}

}  // namespace gala::train
