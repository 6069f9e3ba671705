// gala-train configuration: YAML typing, schema errors that name the key, defaults,
// the no-UEMR switch, and the shipped example.
#include "train/config.h"

#include <gtest/gtest.h>

#include <cmath>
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

// every key of the schema appears, dotted and in backticks, in docs/tools/gala-train.md
void collect_keys(const json& schema, const std::string& prefix, std::vector<std::string>* out) {
  if (!schema.contains("properties")) return;
  for (const auto& [key, sub] : schema["properties"].items()) {
    const std::string path = prefix.empty() ? key : prefix + "." + key;
    out->push_back(path);
    collect_keys(sub, path, out);
  }
}

TEST(ConfigTest, DocsDocumentEverySchemaKey) {
  const json schema = json::parse(embedded_schema("train_config.schema.json"));
  std::vector<std::string> keys;
  collect_keys(schema, "", &keys);
  EXPECT_GT(keys.size(), 50u);
  const std::string doc = value_or_throw(read_file(std::string(GALA_SOURCE_DIR) + "/docs/tools/gala-train.md"));
  for (const auto& k : keys) EXPECT_NE(doc.find("| `" + k + "` |"), std::string::npos) << k << " is not documented";
}

}  // namespace
}  // namespace gala::train
