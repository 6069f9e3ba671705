// The trainer end to end on tiny models: overfitting a handful of fixed pairs, resume
// reproducing the uninterrupted losses, seed determinism, the no-UEMR ablation, encoding.
#include "train/trainer.h"

#include <gtest/gtest.h>

#include <numeric>

#include "pairs/latent_codes.h"
#include "pairs/pair_file.h"
#include "shard/reader.h"
#include "test_util.h"
#include "train/ops.h"

namespace gala::train {
namespace {

using nlohmann::json;

std::unique_ptr<Trainer> make(const json& doc) {
  return value_or_throw(Trainer::create(value_or_throw(config_from_json(doc, "test.yaml"))));
}

std::vector<double> run_steps(Trainer& t, int n) {
  std::vector<double> losses;
  for (int i = 0; i < n; ++i) losses.push_back(value_or_throw(t.step()).loss);
  return losses;
}

TEST(TrainerTest, OverfitsAHandfulOfPairs) {
  // four fixed hand pairs with real motion
  const auto ds = value_or_throw(shard::Dataset::open(testing::dataset_dir()));
  pairs::SamplerOptions so;
  so.num_points = 64;
  so.interval = {pairs::IntervalUnit::kFrames, 6, 6};
  so.augment = false;
  const auto sampler = value_or_throw(pairs::PairSampler::create(ds, so));
  pairs::PairSet set;
  for (int64_t e = 0; e < sampler.num_episodes(); ++e) set.episode_ids.push_back(sampler.episode(e).id());
  set.pairs.resize(4, 64);
  int slot = 0;
  for (int64_t e = 0; e < sampler.num_episodes() && slot < 4; ++e) {
    if (sampler.episode(e).id().rfind("hand", 0) != 0) continue;
    for (int s : {0, 2}) ASSERT_TRUE(sampler.fill_spec({.episode = e, .start_frame = s, .goal_frame = s + 6}, false, s, 0, &set.pairs, slot++).is_ok());
  }
  ASSERT_EQ(slot, 4);
  const std::string pair_path = (testing::temp_dir() / "overfit.gpairs").string();
  ASSERT_TRUE(pairs::write_pair_file(pair_path, set).is_ok());

  json doc = testing::tiny_config((testing::temp_dir() / "overfit").string());
  doc["data"].erase("dataset");
  doc["data"]["fixed_pairs"] = pair_path;
  doc["train"]["batch_size"] = 4;
  doc["train"]["learning_rate"] = 0.005;
  auto t = make(doc);
  std::vector<StepStats> stats;
  for (int i = 0; i < 300; ++i) stats.push_back(value_or_throw(t->step()));
  const auto mean_rec = [&](size_t from, size_t to) {
    double s = 0;
    for (size_t i = from; i < to; ++i) s += stats[i].rec_forward;
    return s / double(to - from);
  };
  const double first = stats[0].rec_forward, last = mean_rec(290, 300);
  EXPECT_LT(last, first / 10) << "first " << first << " last " << last;
  EXPECT_GT(stats.back().codes_used, 0);
  EXPECT_GT(stats.back().perplexity, 0.99);
  EXPECT_LE(stats.back().usage, 1.0);
  EXPECT_GT(stats.back().usage, 0.0);
  RecordProperty("first_rec", std::to_string(first));
  RecordProperty("last_rec", std::to_string(last));
}

TEST(TrainerTest, ResumeReproducesTheUninterruptedLosses) {
  const json doc = testing::tiny_config((testing::temp_dir() / "resume").string());
  auto straight = make(doc);
  const std::vector<double> want = run_steps(*straight, 12);

  auto first = make(doc);
  std::vector<double> got = run_steps(*first, 6);
  const std::string ckpt = (testing::temp_dir() / "resume-6.pt").string();
  ASSERT_TRUE(first->save_checkpoint(ckpt).is_ok());
  first.reset();
  auto second = make(doc);
  ASSERT_TRUE(second->resume(ckpt).is_ok());
  EXPECT_EQ(second->steps_done(), 6);
  const auto rest = run_steps(*second, 6);
  got.insert(got.end(), rest.begin(), rest.end());
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < want.size(); ++i) EXPECT_DOUBLE_EQ(got[i], want[i]) << "step " << i + 1;

  const auto info = value_or_throw(read_checkpoint_info(ckpt));
  EXPECT_EQ(info.step, 6);
  EXPECT_EQ(info.num_points, 64);
  EXPECT_EQ(info.manifest_hash, dataset_manifest_hash(testing::dataset_dir()));
  EXPECT_EQ(info.manifest_hash.size(), 16u);

  // a changed model section is refused, naming it
  json other = doc;
  other["model"]["codebook_size"] = 8;
  auto third = make(other);
  const Status s = third->resume(ckpt);
  EXPECT_FALSE(s.is_ok());
  EXPECT_EQ(s.where().field, "/model");
}

TEST(TrainerTest, SameSeedSameLossesOtherSeedOthers) {
  const json doc = testing::tiny_config((testing::temp_dir() / "seed").string());
  auto a = make(doc), b = make(doc);
  EXPECT_EQ(run_steps(*a, 3), run_steps(*b, 3));
  json other = doc;
  other["seed"] = 4;
  auto c = make(other);
  auto a2 = make(doc);
  EXPECT_NE(run_steps(*a2, 2), run_steps(*c, 2));
}

TEST(TrainerTest, NoUemrAblationTrainsSeparateLatents) {
  json doc = testing::tiny_config((testing::temp_dir() / "ablation").string());
  doc["model"]["uemr"] = false;
  auto t = make(doc);
  const StepStats s = value_or_throw(t->step());
  EXPECT_EQ(s.rec_backward, 0.0);  // forward only
  EXPECT_GT(s.rec_forward, 0.0);
  const std::string ckpt = (testing::temp_dir() / "ablation.pt").string();
  ASSERT_TRUE(t->save_checkpoint(ckpt).is_ok());
  const auto enc = value_or_throw(LatentEncoder::load(ckpt, 1));
  EXPECT_EQ(enc->codes_per_pair(), 4);  // 2 tokens per hand
}

TEST(TrainerTest, TorchScriptEncoderReplacesTheBuiltInOne) {
  const std::string script = (testing::temp_dir() / "encoder.pt").string();
  write_example_torchscript_encoder(script, 8);
  json doc = testing::tiny_config((testing::temp_dir() / "script").string());
  doc["model"]["encoder"]["torchscript"] = script;
  auto t = make(doc);
  auto builtin = make(testing::tiny_config((testing::temp_dir() / "script").string()));
  EXPECT_LT(t->num_parameters(), builtin->num_parameters());  // the frozen encoder adds none
  const StepStats s = value_or_throw(t->step());
  EXPECT_GT(s.rec_forward, 0.0);
  const std::string ckpt = (testing::temp_dir() / "script-ckpt.pt").string();
  ASSERT_TRUE(t->save_checkpoint(ckpt).is_ok());
  EXPECT_TRUE(LatentEncoder::load(ckpt, 1).is_ok());
  doc["model"]["encoder"]["torchscript"] = "/nonexistent/encoder.pt";
  const auto bad = Trainer::create(value_or_throw(config_from_json(doc, "test.yaml")));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().where().field, "/model");
}

TEST(TrainerTest, EncodeWritesTheSidecar) {
  json doc = testing::tiny_config((testing::temp_dir() / "encode").string());
  doc["model"]["language_buckets"] = 8;
  auto t = make(doc);
  run_steps(*t, 3);
  const std::string ckpt = (testing::temp_dir() / "encode.pt").string();
  ASSERT_TRUE(t->save_checkpoint(ckpt).is_ok());
  const std::string out = (testing::temp_dir() / "codes.glc").string();
  EncodeOptions o;
  o.horizon = 5;
  o.output = out;
  o.batch_size = 16;
  o.threads = 1;
  o.quiet = true;
  ASSERT_EQ(value_or_throw(encode_dataset(ckpt, testing::dataset_dir(), o)), out);
  const auto codes = value_or_throw(pairs::read_latent_codes(out));
  EXPECT_EQ(codes.codes_per_frame, 2);
  EXPECT_EQ(codes.codebook_size, 16);
  EXPECT_EQ(codes.horizon, 5);
  ASSERT_EQ(codes.episode_ids.size(), 4u);
  for (size_t e = 0; e < 4; ++e) {
    ASSERT_EQ(codes.episode_frames[e], 24);
    for (int f = 0; f < 24; ++f) {
      for (int k = 0; k < 2; ++k) {
        const int32_t c = codes.at(e, f)[k];
        if (f + 5 >= 24) {
          EXPECT_EQ(c, pairs::kNoCode) << e << " " << f;
        } else {
          EXPECT_GE(c, 0);
          EXPECT_LT(c, 16);
        }
      }
    }
  }
  EXPECT_EQ(codes.description["checkpoint_step"], 3);
  // the same model gives the same file
  const std::string again = (testing::temp_dir() / "codes2.glc").string();
  o.output = again;
  ASSERT_TRUE(encode_dataset(ckpt, testing::dataset_dir(), o).is_ok());
  EXPECT_EQ(value_or_throw(pairs::read_latent_codes(again)).codes, codes.codes);
}

}  // namespace
}  // namespace gala::train
