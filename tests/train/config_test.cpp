// gala-train configuration: YAML typing, schema errors that name the key, defaults,
// the no-UEMR switch, and the shipped example.
#include "train/config.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>
#include <numbers>

#include "core/file.h"
#include "core/json_schema.h"
#include "test_util.h"

namespace gala::train {
namespace {

using nlohmann::json;

TEST(ConfigTest, YamlScalarsAreTyped) {
  const json j = value_or_throw(yaml_to_json("a: 1\nb: 0.5\nc: true\nd: '3'\ne: [1, x]\nf: ~\n", "t.yaml"));
  EXPECT_TRUE(j["a"].is_number_integer());
  EXPECT_TRUE(j["b"].is_number_float());
  EXPECT_TRUE(j["c"].is_boolean());
  EXPECT_TRUE(j["d"].is_string());
  EXPECT_EQ(j["e"][1], "x");
  EXPECT_TRUE(j["f"].is_null());
  const auto bad = yaml_to_json("a: [1, 2\n", "t.yaml");
  ASSERT_FALSE(bad.is_ok());
  EXPECT_NE(bad.status().message().find("line"), std::string::npos);
}

TEST(ConfigTest, DefaultsAndValues) {
  const TrainConfig c = value_or_throw(config_from_json({{"data", {{"dataset", "x"}}}}, "c.yaml"));
  EXPECT_EQ(c.device, "cpu");
  EXPECT_EQ(c.data.sampler.num_points, 256);
  EXPECT_EQ(c.model.codebook_size, 64);
  EXPECT_TRUE(c.model.bidirectional);
  EXPECT_TRUE(c.data.sampler.augment);
  // gala's choice, measured in docs/study.md: rotations up to 30°, not all of SO(3)
  EXPECT_NEAR(c.data.sampler.augment_ranges.max_rotation_rad, 30 * std::numbers::pi / 180, 1e-12);
  const TrainConfig t = value_or_throw(config_from_json(testing::tiny_config("/tmp/o"), "c.yaml"));
  EXPECT_EQ(t.model.latent_tokens, 2);
  EXPECT_EQ(t.data.sampler.num_points, 64);
  EXPECT_EQ(t.data.sampler.seed, 3u);
  EXPECT_EQ(t.train.batch_size, 8);
}

TEST(ConfigTest, UnknownKeyIsNamed) {
  json j = testing::tiny_config("/tmp/o");
  j["model"]["codebok_size"] = 8;
  const auto r = config_from_json(j, "c.yaml");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/model");
  EXPECT_NE(r.status().message().find("codebok_size"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().to_string().find("c.yaml"), std::string::npos);
}

TEST(ConfigTest, BadValueIsNamed) {
  json j = testing::tiny_config("/tmp/o");
  j["train"]["batch_size"] = 0;
  auto r = config_from_json(j, "c.yaml");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/train/batch_size");
  j = testing::tiny_config("/tmp/o");
  j["data"]["normalization"] = "global";
  r = config_from_json(j, "c.yaml");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/data/normalization");
  j = testing::tiny_config("/tmp/o");
  j["model"]["heads"] = 3;
  r = config_from_json(j, "c.yaml");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/model/heads");
}

TEST(ConfigTest, LearningRateWarmUpAndCosineSchedule) {
  json j = testing::tiny_config("/tmp/o");
  j["train"].update({{"steps", 110}, {"learning_rate", 1e-3}, {"warmup_steps", 10}});
  OptimConfig c = value_or_throw(config_from_json(j, "c.yaml")).train;
  EXPECT_EQ(c.lr_schedule, "constant");
  // linear warm-up over steps 0 … 9, then constant
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 0), 1e-4);
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 4), 5e-4);
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 9), 1e-3);
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 109), 1e-3);
  // cosine from 1e-3 at step 10 to 1e-5 at step 110: the mean of both halfway (step 60)
  j["train"].update({{"lr_schedule", "cosine"}, {"min_learning_rate", 1e-5}});
  c = value_or_throw(config_from_json(j, "c.yaml")).train;
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 9), 1e-3);
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 10), 1e-3);
  EXPECT_NEAR(learning_rate_at(c, 60), 0.5 * (1e-3 + 1e-5), 1e-15);
  EXPECT_NEAR(learning_rate_at(c, 35), 1e-5 + 0.5 * (1e-3 - 1e-5) * (1 + std::cos(std::numbers::pi / 4)), 1e-15);
  EXPECT_NEAR(learning_rate_at(c, 109), 1e-5 + 0.5 * (1e-3 - 1e-5) * (1 + std::cos(0.99 * std::numbers::pi)), 1e-15);
  EXPECT_DOUBLE_EQ(learning_rate_at(c, 500), 1e-5);  // past the end: the final rate
  for (int64_t s = 11; s < 110; ++s) EXPECT_LT(learning_rate_at(c, s), learning_rate_at(c, s - 1)) << s;

  // a final rate above the peak and an unknown schedule are named
  j["train"]["min_learning_rate"] = 2e-3;
  auto r = config_from_json(j, "c.yaml");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/train/min_learning_rate");
  j["train"]["min_learning_rate"] = 0;
  j["train"]["lr_schedule"] = "linear";
  r = config_from_json(j, "c.yaml");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/train/lr_schedule");
}

TEST(ConfigTest, GradAccumulationMustDivideTheBatch) {
  json j = testing::tiny_config("/tmp/o");
  EXPECT_EQ(value_or_throw(config_from_json(j, "c.yaml")).train.grad_accumulation, 1);  // the default
  j["train"]["grad_accumulation"] = 4;
  const TrainConfig c = value_or_throw(config_from_json(j, "c.yaml"));
  EXPECT_EQ(c.train.grad_accumulation, 4);
  EXPECT_EQ(c.train.batch_size, 8);  // still the pairs of one optimiser step
  // 8 pairs do not split into 3 equal micro-batches
  j["train"]["grad_accumulation"] = 3;
  auto r = config_from_json(j, "c.yaml");
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().where().field, "/train/grad_accumulation");
  EXPECT_NE(r.status().message().find("train.batch_size 8 is not divisible by train.grad_accumulation 3"),
            std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().to_string().find("c.yaml"), std::string::npos);
  // below 1 and non-integers are schema errors naming the key
  for (const json& bad : {json(0), json(-2), json(1.5)}) {
    j["train"]["grad_accumulation"] = bad;
    r = config_from_json(j, "c.yaml");
    ASSERT_FALSE(r.is_ok()) << bad;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(r.status().where().field, "/train/grad_accumulation") << bad;
  }
}

TEST(ConfigTest, NoUemrSwitchesOffAllThreeDesigns) {
  json j = testing::tiny_config("/tmp/o");
  j["model"]["uemr"] = false;
  const TrainConfig c = value_or_throw(config_from_json(j, "c.yaml"));
  EXPECT_FALSE(c.model.uemr);
  EXPECT_FALSE(c.model.bidirectional);
  EXPECT_FALSE(c.data.sampler.augment);
}

TEST(ConfigTest, ShippedExampleIsValid) {
  const TrainConfig c = value_or_throw(load_config(std::string(GALA_SOURCE_DIR) + "/examples/train_tiny.yaml"));
  EXPECT_EQ(c.train.steps, 200);
  // relative paths resolve against the file's folder
  EXPECT_EQ(c.data.dataset, std::string(GALA_SOURCE_DIR) + "/examples/gala-example");
}

TEST(ConfigTest, SettingsOverrideKeysWithTypedValues) {
  json patch = json::object();
  ASSERT_TRUE(merge_setting("model.uemr=false", &patch).is_ok());
  ASSERT_TRUE(merge_setting("data.augment.scale=[0.9, 1.1]", &patch).is_ok());
  ASSERT_TRUE(merge_setting("seed=7", &patch).is_ok());
  ASSERT_TRUE(merge_setting("data.camera='3'", &patch).is_ok());
  ASSERT_TRUE(merge_setting("model.uemr=true", &patch).is_ok());  // the later one wins
  EXPECT_EQ(patch["model"]["uemr"], true);
  EXPECT_EQ(patch["data"]["augment"]["scale"], json::array({0.9, 1.1}));
  EXPECT_TRUE(patch["seed"].is_number_integer());
  EXPECT_EQ(patch["data"]["camera"], "3");
  json j = testing::tiny_config("/tmp/o");
  j.merge_patch(patch);
  const TrainConfig c = value_or_throw(config_from_json(j, "c.yaml"));
  EXPECT_EQ(c.seed, 7u);
  EXPECT_DOUBLE_EQ(c.data.sampler.augment_ranges.scale_min, 0.9);
  for (const char* bad : {"model.uemr", "=1", "model..uemr=1", "model.uemr=", "a=[1, 2"}) {
    json p2 = json::object();
    const Status st = merge_setting(bad, &p2);
    EXPECT_FALSE(st.is_ok()) << bad;
    EXPECT_NE(st.to_string().find(bad), std::string::npos) << st.to_string();
  }
}

TEST(ConfigTest, PaperPresetHoldsThePapersValues) {
  const TrainConfig c = value_or_throw(load_config(std::string(GALA_SOURCE_DIR) + "/configs/paper.yaml",
                                                   {{"data", {{"dataset", "/tmp/d"}}}}));
  EXPECT_EQ(c.data.sampler.num_points, 1024);  // N = 1024 (Sec. III-A-1)
  EXPECT_TRUE(c.model.uemr);
  EXPECT_TRUE(c.model.bidirectional);          // Eq. 6
  EXPECT_TRUE(c.data.sampler.augment);         // Eq. 4
  EXPECT_NEAR(c.data.sampler.augment_ranges.max_rotation_rad, 30 * std::numbers::pi / 180, 1e-12);  // gala's
  EXPECT_TRUE(c.data.sampler.duplicate_single_arm);
  EXPECT_TRUE(c.model.visual.enabled);         // visual and geometric latents (Sec. III-A)
  EXPECT_GT(c.model.language_buckets, 0);      // E_G(X_s, X_g, ℓ)
  EXPECT_EQ(c.data.sampler.normalization, pairs::NormalizationScope::kPerHand);
  // docs/method.md's table names every key the preset sets
  const json doc = value_or_throw(yaml_to_json(
      value_or_throw(read_file(std::string(GALA_SOURCE_DIR) + "/configs/paper.yaml")), "paper.yaml"));
  const std::string method = value_or_throw(read_file(std::string(GALA_SOURCE_DIR) + "/docs/method.md"));
  std::vector<std::string> keys;
  const std::function<void(const json&, const std::string&)> walk = [&](const json& n, const std::string& prefix) {
    for (const auto& [k, v] : n.items()) {
      const std::string path = prefix.empty() ? k : prefix + "." + k;
      if (v.is_object()) walk(v, path);
      else keys.push_back(path);
    }
  };
  walk(doc, "");
  EXPECT_GT(keys.size(), 40u);
  for (const auto& k : keys) EXPECT_NE(method.find("| `" + k + "` |"), std::string::npos) << k << " is not in docs/method.md";
}

// data.datasets: each entry's path, weight, interval (what it leaves out from
// data.interval) and log name (the path's last part by default)
TEST(ConfigTest, DatasetsMixtureIsRead) {
  json j = testing::tiny_config("/tmp/o");
  j["data"].erase("dataset");
  j["data"]["interval"] = {{"unit", "frames"}, {"min", 1}, {"max", 8}};
  j["data"]["datasets"] = json::parse(R"([
    {"path": "/data/robots/", "weight": 2},
    {"path": "/data/humans/manifest.json", "weight": 0.5, "interval": {"min": 5, "max": 30}},
    {"path": "/data/extra.gshard", "interval": {"unit": "seconds", "max": 3}},
    {"path": "/data/more", "name": "custom"}
  ])");
  const TrainConfig c = value_or_throw(config_from_json(j, "c.yaml"));
  EXPECT_TRUE(c.data.dataset.empty());
  ASSERT_EQ(c.data.datasets.size(), 4u);
  const auto& d = c.data.datasets;
  EXPECT_EQ(d[0].path, "/data/robots/");
  EXPECT_EQ(d[0].weight, 2);
  EXPECT_FALSE(d[0].interval.has_value());
  EXPECT_EQ(d[1].weight, 0.5);
  ASSERT_TRUE(d[1].interval.has_value());
  EXPECT_EQ(d[1].interval->unit, pairs::IntervalUnit::kFrames);
  EXPECT_EQ(d[1].interval->min, 5);
  EXPECT_EQ(d[1].interval->max, 30);
  EXPECT_EQ(d[2].weight, 1);
  ASSERT_TRUE(d[2].interval.has_value());
  EXPECT_EQ(d[2].interval->unit, pairs::IntervalUnit::kSeconds);
  EXPECT_EQ(d[2].interval->min, 1);  // from data.interval
  EXPECT_EQ(d[2].interval->max, 3);
  EXPECT_EQ(d[0].name, "robots");
  EXPECT_EQ(d[1].name, "humans");
  EXPECT_EQ(d[2].name, "extra");
  EXPECT_EQ(d[3].name, "custom");
}

// exactly one data source; the error names the second one given
TEST(ConfigTest, DataSourcesExcludeEachOther) {
  json base = testing::tiny_config("/tmp/o");
  base["data"].erase("dataset");
  const json mixture = json::array({{{"path", "/a"}}});
  const auto field_of = [&](const json& data_patch) {
    json j = base;
    j["data"].update(data_patch);
    const auto r = config_from_json(j, "c.yaml");
    EXPECT_FALSE(r.is_ok()) << data_patch.dump();
    return r.is_ok() ? std::string("ok") : r.status().where().field;
  };
  EXPECT_EQ(field_of({{"dataset", "/x"}, {"datasets", mixture}}), "/data/datasets");
  EXPECT_EQ(field_of({{"dataset", "/x"}, {"fixed_pairs", "/p.gpairs"}}), "/data/fixed_pairs");
  EXPECT_EQ(field_of({{"datasets", mixture}, {"fixed_pairs", "/p.gpairs"}}), "/data/fixed_pairs");
  EXPECT_EQ(field_of(json::object()), "/data/dataset");
  json both = base;
  both["data"]["dataset"] = "/x";
  both["data"]["datasets"] = mixture;
  EXPECT_NE(config_from_json(both, "c.yaml").status().message().find("exclude each other"), std::string::npos);
}

// a bad entry is named by its JSON path: weight <= 0, an empty list, a missing path, an
// unknown key, two entries logged under one name
TEST(ConfigTest, BadMixtureEntriesAreNamed) {
  const auto field_of = [](const json& datasets) {
    json j = testing::tiny_config("/tmp/o");
    j["data"].erase("dataset");
    j["data"]["datasets"] = datasets;
    const auto r = config_from_json(j, "c.yaml");
    EXPECT_FALSE(r.is_ok()) << datasets.dump();
    return r.is_ok() ? std::string("ok") : r.status().where().field;
  };
  EXPECT_EQ(field_of(json::parse(R"([{"path": "/a"}, {"path": "/b", "weight": 0}])")), "/data/datasets/1/weight");
  EXPECT_EQ(field_of(json::parse(R"([{"path": "/a", "weight": -2}])")), "/data/datasets/0/weight");
  EXPECT_EQ(field_of(json::array()), "/data/datasets");
  EXPECT_EQ(field_of(json::parse(R"([{"weight": 1}])")), "/data/datasets/0");
  EXPECT_EQ(field_of(json::parse(R"([{"path": "/a", "wieght": 1}])")), "/data/datasets/0");
  EXPECT_EQ(field_of(json::parse(R"([{"path": "/a", "interval": {"max": 0}}])")), "/data/datasets/0/interval/max");
  EXPECT_EQ(field_of(json::parse(R"([{"path": "/x/a"}, {"path": "/y/a/"}])")), "/data/datasets/1/name");
  // named apart, the same folder names are fine
  json j = testing::tiny_config("/tmp/o");
  j["data"].erase("dataset");
  j["data"]["datasets"] = json::parse(R"([{"path": "/x/a"}, {"path": "/y/a", "name": "a2"}])");
  EXPECT_TRUE(config_from_json(j, "c.yaml").is_ok());
}

// relative entry paths resolve against the YAML file's folder, like data.dataset
TEST(ConfigTest, MixturePathsResolveAgainstTheFile) {
  const auto dir = testing::temp_dir() / "mixture-config";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "run.yaml").string();
  throw_if_error(write_file_atomic(path,
                                   "data:\n  datasets:\n    - {path: robots/, weight: 2}\n"
                                   "    - {path: /abs/humans, interval: {min: 5, max: 30, unit: frames}}\n"));
  const TrainConfig c = value_or_throw(load_config(path));
  ASSERT_EQ(c.data.datasets.size(), 2u);
  EXPECT_EQ(c.data.datasets[0].path, (dir / "robots/").lexically_normal().string());
  EXPECT_EQ(c.data.datasets[1].path, "/abs/humans");
  EXPECT_EQ(c.data.datasets[0].name, "robots");
  // --dataset (a merge patch with the others removed) replaces the mixture
  json patch;
  patch["data"]["dataset"] = "/other";
  patch["data"]["datasets"] = nullptr;
  patch["data"]["fixed_pairs"] = nullptr;
  const TrainConfig single = value_or_throw(load_config(path, patch));
  EXPECT_TRUE(single.data.datasets.empty());
  EXPECT_EQ(single.data.dataset, "/other");
}

// the checkpoint's hash covers every dataset of a mixture and its weight; the single form
// keeps the dataset's own manifest hash
TEST(ConfigTest, MixtureManifestHashCoversEveryDatasetAndWeight) {
  const std::string a = testing::example_dir("hash-a", 1, 1, 21), b = testing::example_dir("hash-b", 1, 1, 22);
  DataConfig single;
  single.dataset = a;
  EXPECT_EQ(data_manifest_hash(single), dataset_manifest_hash(a));
  EXPECT_EQ(dataset_manifest_hash(a).size(), 16u);
  EXPECT_NE(dataset_manifest_hash(a), dataset_manifest_hash(b));
  DataConfig mix;
  mix.datasets = {{.path = a, .weight = 2}, {.path = b, .weight = 1}};
  const std::string h = data_manifest_hash(mix);
  EXPECT_EQ(h.size(), 16u);
  DataConfig reweighted = mix;
  reweighted.datasets[1].weight = 3;
  DataConfig swapped = mix;
  swapped.datasets[1].path = a;
  DataConfig renamed = mix;
  renamed.datasets[0].name = "other";  // the log name is not part of the data
  EXPECT_NE(data_manifest_hash(reweighted), h);
  EXPECT_NE(data_manifest_hash(swapped), h);
  EXPECT_EQ(data_manifest_hash(renamed), h);
}

// every key of the schema appears, dotted and in backticks, in docs/tools/gala-train.md;
// a shared definition ($ref) counts under each key that uses it, an array's entries as
// `key[].entry_key`
void collect_keys(const json& root, const json& schema, const std::string& prefix, std::vector<std::string>* out) {
  if (schema.contains("$ref")) {
    const std::string ref = schema["$ref"].get<std::string>();
    const std::string defs = "#/definitions/";
    if (ref.rfind(defs, 0) == 0) collect_keys(root, root["definitions"][ref.substr(defs.size())], prefix, out);
    return;
  }
  if (schema.contains("items")) collect_keys(root, schema["items"], prefix + "[]", out);
  if (!schema.contains("properties")) return;
  for (const auto& [key, sub] : schema["properties"].items()) {
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    out->push_back(path);
    collect_keys(root, sub, path, out);
  }
}

TEST(ConfigTest, DocsDocumentEverySchemaKey) {
  const json schema = json::parse(embedded_schema("train_config.schema.json"));
  std::vector<std::string> keys;
  collect_keys(schema, schema, "", &keys);
  EXPECT_GT(keys.size(), 50u);
  // the shared interval definition is reached from both its uses
  EXPECT_NE(std::find(keys.begin(), keys.end(), "data.interval.unit"), keys.end());
  EXPECT_NE(std::find(keys.begin(), keys.end(), "data.datasets[].interval.max"), keys.end());
  const std::string doc = value_or_throw(read_file(std::string(GALA_SOURCE_DIR) + "/docs/tools/gala-train.md"));
  for (const auto& k : keys) EXPECT_NE(doc.find("| `" + k + "` |"), std::string::npos) << k << " is not documented";
}

}  // namespace
}  // namespace gala::train
