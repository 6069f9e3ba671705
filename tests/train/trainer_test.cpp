// The trainer end to end on tiny models: overfitting a handful of fixed pairs, resume
// reproducing the uninterrupted losses, seed determinism, the no-UEMR ablation, encoding,
// gradient accumulation against the full batch.
#include "train/trainer.h"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numeric>

#include <fmt/format.h>

#include "core/file.h"
#include "pairs/features.h"
#include "pairs/latent_codes.h"
#include "pairs/pair_file.h"
#include "shard/reader.h"
#include "test_util.h"
#include "tool_run.h"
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

// `total` steps in one run, and again as `at` steps, a checkpoint at `ckpt`, a fresh
// trainer resumed from it and the remaining steps: the losses must be the same, step for
// step. Returns both trainers for further checks.
struct ResumeRuns {
  std::unique_ptr<Trainer> straight, resumed;
};
ResumeRuns expect_resume_reproduces(const json& doc, int at, int total, const std::string& ckpt) {
  ResumeRuns r{make(doc), nullptr};
  const std::vector<double> want = run_steps(*r.straight, total);
  auto first = make(doc);
  std::vector<double> got = run_steps(*first, at);
  throw_if_error(first->save_checkpoint(ckpt));
  first.reset();
  r.resumed = make(doc);
  throw_if_error(r.resumed->resume(ckpt));
  EXPECT_EQ(r.resumed->steps_done(), at);
  const auto rest = run_steps(*r.resumed, total - at);
  got.insert(got.end(), rest.begin(), rest.end());
  EXPECT_EQ(got.size(), want.size());
  for (size_t i = 0; i < std::min(want.size(), got.size()); ++i) EXPECT_DOUBLE_EQ(got[i], want[i]) << "step " << i + 1;
  return r;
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
  for (int64_t e = 0; e < sampler.num_episodes(); ++e) set.episode_ids.push_back(sampler.episode_id(e));
  set.pairs.resize(4, 64);
  int slot = 0;
  for (int64_t e = 0; e < sampler.num_episodes() && slot < 4; ++e) {
    if (sampler.episode_id(e).rfind("hand", 0) != 0) continue;
    for (int s : {0, 2})
      ASSERT_TRUE(
          sampler.fill_spec({.episode = e, .start_frame = s, .goal_frame = s + 6}, false, s, 0, &set.pairs, slot++)
              .is_ok());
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
  const std::string ckpt = (testing::temp_dir() / "resume-6.pt").string();
  expect_resume_reproduces(doc, 6, 12, ckpt);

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

// a grippers-only and a hands-only dataset mixed 3:1, the hands with their own interval
json mixture_config(const std::string& name) {
  json doc = testing::tiny_config((testing::temp_dir() / name).string());
  doc["data"].erase("dataset");
  doc["data"]["datasets"] = {{{"path", testing::example_dir("mix-grippers", 2, 0, 31)}, {"weight", 3}},
                             {{"path", testing::example_dir("mix-hands", 0, 2, 32)},
                              {"weight", 1},
                              {"interval", {{"unit", "frames"}, {"min", 5}, {"max", 9}}}}};
  return doc;
}

// Each step reports its pairs per dataset entry and per embodiment, each summing to the
// batch; over 60 steps (480 pairs) the gripper dataset's share is near its 3/4 weight. A
// checkpoint carries the mixture's hash: the same mixture resumes with the same losses,
// one with another weight is refused.
TEST(TrainerTest, MixtureCountsPairsPerDatasetAndEmbodiment) {
  const json doc = mixture_config("mixture");
  auto t = make(doc);
  int64_t grippers = 0;
  for (int i = 0; i < 60; ++i) {
    const StepStats st = value_or_throw(t->step());
    for (const auto& [name, n] : st.datasets) EXPECT_TRUE(name == "mix-grippers" || name == "mix-hands") << name;
    int sum = 0, embodied = 0;
    for (const auto& [name, n] : st.datasets) sum += n;
    for (const auto& [name, n] : st.embodiments) embodied += n;
    EXPECT_EQ(sum, 8);
    EXPECT_EQ(embodied, 8);
    // one embodiment per dataset: their counts agree
    const auto count = [](const std::map<std::string, int>& m, const char* key) {
      const auto it = m.find(key);
      return it == m.end() ? 0 : it->second;
    };
    EXPECT_EQ(count(st.embodiments, "synthetic_gripper"), count(st.datasets, "mix-grippers"));
    EXPECT_EQ(count(st.embodiments, "synthetic_hand"), count(st.datasets, "mix-hands"));
    grippers += count(st.datasets, "mix-grippers");
    if (i == 0) {
      const json j = st.to_json();
      EXPECT_EQ(j["datasets"], json(st.datasets));
      EXPECT_EQ(j["embodiments"], json(st.embodiments));
    }
  }
  // 480 draws of p = 0.75: σ ≈ 0.02
  EXPECT_NEAR(double(grippers) / 480, 0.75, 0.08);
  RecordProperty("gripper_share", std::to_string(double(grippers) / 480));

  const std::string ckpt = (testing::temp_dir() / "mixture-6.pt").string();
  expect_resume_reproduces(doc, 6, 10, ckpt);
  EXPECT_EQ(value_or_throw(read_checkpoint_info(ckpt)).manifest_hash,
            data_manifest_hash(value_or_throw(config_from_json(doc, "t.yaml")).data));
  json reweighted = doc;
  reweighted["data"]["datasets"][1]["weight"] = 2;
  const Status s = make(reweighted)->resume(ckpt);
  EXPECT_FALSE(s.is_ok());
  EXPECT_EQ(s.where().field, "manifest_hash");
}

// The single data.dataset form logs embodiments but no dataset counts.
TEST(TrainerTest, SingleDatasetLogsEmbodimentsOnly) {
  auto t = make(testing::tiny_config((testing::temp_dir() / "single-counts").string()));
  const StepStats st = value_or_throw(t->step());
  EXPECT_TRUE(st.datasets.empty());
  int sum = 0;
  for (const auto& [name, n] : st.embodiments) sum += n;
  EXPECT_EQ(sum, 8);
  const json j = st.to_json();
  EXPECT_FALSE(j.contains("datasets"));
  EXPECT_TRUE(j.contains("embodiments"));
}

// A sampler error about one entry of the mixture names it as a JSON path.
TEST(TrainerTest, MixtureEntryErrorsNameTheEntry) {
  json doc = mixture_config("mixture-bad");
  doc["data"]["datasets"][1]["interval"] = {{"min", 40}, {"max", 50}};  // longer than its episodes
  const auto r = Trainer::create(value_or_throw(config_from_json(doc, "t.yaml")));
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/data/datasets/1/interval");
  EXPECT_EQ(r.status().where().path, testing::example_dir("mix-hands", 0, 2, 32));
  // an entry whose dataset does not open: the reader's message and path, the entry's field
  doc = mixture_config("mixture-missing");
  const std::string missing = (testing::temp_dir() / "no-such-dataset").string();
  doc["data"]["datasets"][1]["path"] = missing;
  const auto m = Trainer::create(value_or_throw(config_from_json(doc, "t.yaml")));
  ASSERT_FALSE(m.is_ok());
  EXPECT_EQ(m.status().where().field, "/data/datasets/1/path");
  EXPECT_EQ(m.status().where().path, missing);
}

// every step uses the scheduled rate, also after a resume; the rate changes the training
TEST(TrainerTest, StepsFollowTheLearningRateScheduleAcrossAResume) {
  json doc = testing::tiny_config((testing::temp_dir() / "schedule").string());
  doc["train"].update({{"steps", 8}, {"learning_rate", 2e-3}, {"warmup_steps", 3}, {"lr_schedule", "cosine"},
                       {"min_learning_rate", 1e-4}});
  const OptimConfig oc = value_or_throw(config_from_json(doc, "test.yaml")).train;
  auto first = make(doc);
  std::vector<double> losses;
  for (int64_t s = 0; s < 4; ++s) {
    const StepStats st = value_or_throw(first->step());
    EXPECT_DOUBLE_EQ(st.learning_rate, learning_rate_at(oc, s)) << "step " << s;
    EXPECT_DOUBLE_EQ(st.to_json().at("lr").get<double>(), st.learning_rate);
    losses.push_back(st.loss);
  }
  const std::string ckpt = (testing::temp_dir() / "schedule-4.pt").string();
  ASSERT_TRUE(first->save_checkpoint(ckpt).is_ok());
  first.reset();
  auto second = make(doc);
  ASSERT_TRUE(second->resume(ckpt).is_ok());
  for (int64_t s = 4; s < 8; ++s) {
    const StepStats st = value_or_throw(second->step());
    EXPECT_DOUBLE_EQ(st.learning_rate, learning_rate_at(oc, s)) << "step " << s;
    losses.push_back(st.loss);
  }
  // the same run with a constant rate takes other steps (from the second on)
  json constant = doc;
  constant["train"].erase("lr_schedule");
  constant["train"]["warmup_steps"] = 0;
  auto flat = make(constant);
  const std::vector<double> flat_losses = run_steps(*flat, 8);
  EXPECT_DOUBLE_EQ(flat_losses[0], losses[0]);  // the first loss precedes any update
  EXPECT_NE(flat_losses[1], losses[1]);
}

// the tiny model with a dead-code check every second step that restarts codes unused
// for two steps (EMA count 0.9² = 0.81 below 0.85) and a gradient clip that binds, so
// that the accumulated step must defer the EMA, the restarts and the clip to its end
json accumulation_config(const std::string& name, int accumulation) {
  json doc = testing::tiny_config((testing::temp_dir() / name).string());
  doc["model"]["restart_every"] = 2;
  doc["model"]["dead_code_threshold"] = 0.85;
  doc["train"]["grad_clip"] = 0.02;
  doc["train"]["grad_accumulation"] = accumulation;
  return doc;
}

// ||a − b|| / ||a|| over a tensor (Euclidean; ||a − b|| for a zero tensor)
double relative_difference(const std::vector<float>& a, const std::vector<float>& b) {
  double diff = 0, scale = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    diff += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
    scale += double(a[i]) * a[i];
  }
  return scale > 0 ? std::sqrt(diff / scale) : std::sqrt(diff);
}

// Two runs' model states after one step from the same state agree to 1e-4 of each
// tensor's norm. Not bit for bit: micro-batches sum gradients and EMA statistics in
// another order and run the matrix products over other row counts, so float rounding
// differs (~1e-7 relative), and Adam's step turns that into up to ~3e-5 in entries whose
// gradient is near zero. The key bias of attention (entries [dim, 2·dim) of
// in_proj_bias) is the extreme case: it adds the same logit to every key of a query, so
// its exact gradient is 0 and what Adam makes of the rounding noise differs between the
// runs; it has no effect on any output and is only held to 1e-5 absolute.
// The codebooks' EMA statistics are compared by what no tie changes. Codes initialised
// from equal rows (a single-arm cloud fed to both branches, an empty side) are equal, so
// which of them a row takes follows the rounding: per code the counts and sums differ,
// their totals over the codes (Σ count, Σ sum per dimension) do not, and an EMA step per
// micro-batch or a missing one changes those.
void expect_same_state(const std::vector<std::pair<std::string, std::vector<float>>>& a,
                       const std::vector<std::pair<std::string, std::vector<float>>>& b, int dim,
                       const std::string& what) {
  ASSERT_EQ(a.size(), b.size());
  size_t dims = 0;  // the codebook's code dimension, from "codebook" before its EMA tensors
  for (size_t i = 0; i < a.size(); ++i) {
    const std::string& name = a[i].first;
    ASSERT_EQ(name, b[i].first);
    ASSERT_EQ(a[i].second.size(), b[i].second.size());
    std::vector<float> x = a[i].second, y = b[i].second;
    if (name.ends_with("self_attn.in_proj_bias")) {
      for (size_t j = size_t(dim); j < size_t(2 * dim); ++j) {
        EXPECT_NEAR(x[j], y[j], 1e-5) << what << " " << name << "[" << j << "]";
        x[j] = y[j] = 0;
      }
    }
    const auto totals = [&](const std::vector<float>& v, size_t columns) {
      std::vector<float> t(columns, 0.0f);
      for (size_t j = 0; j < v.size(); ++j) t[j % columns] += v[j];
      return t;
    };
    if (name.ends_with("codebook")) {
      // code vectors: ema_sum / ema_count of each code, checked through those below
      for (size_t j = i + 1; j < a.size(); ++j)
        if (a[j].first == name.substr(0, name.size() - 8) + "ema_count") dims = x.size() / a[j].second.size();
      continue;
    }
    if (name.ends_with("ema_count")) {
      x = totals(x, 1), y = totals(y, 1);
    } else if (name.ends_with("ema_sum")) {
      ASSERT_GT(dims, 0u) << name;
      x = totals(x, dims), y = totals(y, dims);
    }
    const double tol = name.ends_with("ema_count") || name.ends_with("ema_sum") ? 1e-5 : 1e-4;
    EXPECT_LE(relative_difference(x, y), tol) << what << " " << name;
  }
}

// Each step is compared from one shared state: the full-batch run's checkpoint before it.
// Run side by side for several steps, the two runs drift apart by more than rounding,
// differently on different CPUs: Adam's first steps turn the rounding noise of gradient
// entries near zero into steps of the whole learning rate, and a later near-tie in the
// code search then picks another code and another restart (measured: the same restarts
// through OpenBLAS's kernels on an Intel Xeon, two more at step 2 on an AMD EPYC).
struct SharedStateSteps {
  std::vector<StepStats> want;  // the full-batch run's steps
  std::vector<std::vector<StepStats>> got;  // [k][step] of each accumulation in `ks`
};

SharedStateSteps compare_from_shared_states(const std::function<json(const std::string&, int)>& config,
                                            const std::string& name, int steps, const std::vector<int>& ks,
                                            int dim, bool check_state = true) {
  SharedStateSteps r;
  r.got.resize(ks.size());
  std::string ckpt;  // the full-batch run before the step ("" = its initial state)
  for (int i = 0; i < steps; ++i) {
    auto full = make(config(name + "-full", 1));
    if (!ckpt.empty()) throw_if_error(full->resume(ckpt));
    r.want.push_back(value_or_throw(full->step()));
    for (size_t j = 0; j < ks.size(); ++j) {
      auto acc = make(config(name + "-" + std::to_string(ks[j]), ks[j]));
      if (!ckpt.empty()) throw_if_error(acc->resume(ckpt));
      r.got[j].push_back(value_or_throw(acc->step()));
      // an EMA step or clip per micro-batch would be off by far more than rounding
      if (check_state)
        expect_same_state(full->model_state(), acc->model_state(), dim,
                          fmt::format("K {} after step {}", ks[j], i + 1));
    }
    ckpt = (testing::temp_dir() / fmt::format("{}-full-{}.pt", name, i + 1)).string();
    throw_if_error(full->save_checkpoint(ckpt));
  }
  return r;
}

TEST(TrainerTest, GradAccumulationMatchesTheFullBatch) {
  const SharedStateSteps r = compare_from_shared_states(accumulation_config, "accum", 4, {2, 4}, 16);
  const std::vector<StepStats>& want = r.want;
  for (size_t j = 0; j < 2; ++j) {
    const int k = j == 0 ? 2 : 4;
    const std::vector<StepStats>& got = r.got[j];
    for (size_t i = 0; i < want.size(); ++i) {
      // statistics of the whole step: the same pairs, losses, code histogram and restarts
      EXPECT_NEAR(got[i].loss, want[i].loss, 1e-5 * want[i].loss) << "K " << k << " step " << i + 1;
      // the accumulated gradient is the full batch's mean gradient (clipped once, after)
      EXPECT_NEAR(got[i].grad_norm, want[i].grad_norm, 1e-5 * want[i].grad_norm) << "K " << k << " step " << i + 1;
      EXPECT_GT(want[i].grad_norm, 0.02);  // the clip binds
      EXPECT_NEAR(got[i].rec_forward, want[i].rec_forward, 1e-5 * want[i].rec_forward);
      EXPECT_NEAR(got[i].commitment, want[i].commitment, 1e-5 * want[i].commitment);
      // a tie between equal codes may move a row to its twin (expect_same_state)
      EXPECT_NEAR(got[i].codes_used, want[i].codes_used, 1) << "K " << k << " step " << i + 1;
      EXPECT_NEAR(got[i].dead_restarts, want[i].dead_restarts, 1) << "K " << k << " step " << i + 1;
      EXPECT_EQ(got[i].batch_size, 8);
    }
  }
  // the case tests the deferred restarts (some happened) and compared the EMA codebook
  // and its statistics among the model's tensors
  EXPECT_GT(want[1].dead_restarts + want[3].dead_restarts, 0);
  const auto state = make(accumulation_config("accum-names", 1))->model_state();
  for (const char* name : {"quantizer.codebook", "quantizer.ema_count", "quantizer.ema_sum"})
    EXPECT_NE(std::ranges::find_if(state, [&](const auto& e) { return e.first == name; }), state.end()) << name;
}

TEST(TrainerTest, GradAccumulationWithTheVisualBranchMatchesTheFullBatch) {
  const auto config = [](const std::string& name, int k) {
    json doc = testing::tiny_visual_config((testing::temp_dir() / name).string());
    doc["train"]["batch_size"] = 4;
    doc["train"]["grad_accumulation"] = k;
    return doc;
  };
  // the weights are compared by GradAccumulationMatchesTheFullBatch (the same accumulation
  // code): here the visual branch's gradient is so small at first that Adam's step of its
  // entries follows their rounding noise (visual_queries 15 % apart after step 1, on AMD's
  // OpenBLAS kernels), so the visual losses of each step are what is compared
  const SharedStateSteps r = compare_from_shared_states(config, "accum-visual", 3, {2}, 16, /*check_state=*/false);
  for (size_t i = 0; i < r.want.size(); ++i) {
    const StepStats &w = r.want[i], &g = r.got[0][i];
    EXPECT_NEAR(g.loss, w.loss, 1e-5 * w.loss) << "step " << i + 1;
    EXPECT_NEAR(g.grad_norm, w.grad_norm, 1e-5 * w.grad_norm) << "step " << i + 1;
    EXPECT_NEAR(g.image_rec_forward, w.image_rec_forward, 1e-5 * w.image_rec_forward) << "step " << i + 1;
    // at step 1 the codebook is the encoder's rows (loss ~1e-12): rounding, not a result
    EXPECT_NEAR(g.visual_codebook_loss, w.visual_codebook_loss, 1e-5 * w.visual_codebook_loss + 1e-9)
        << "step " << i + 1;
    EXPECT_NEAR(g.visual_codes_used, w.visual_codes_used, 1) << "step " << i + 1;
    EXPECT_GT(w.image_rec_forward, 0);
  }
}

TEST(TrainerTest, ResumeWithGradAccumulationReproducesTheUninterruptedRun) {
  const json doc = accumulation_config("accum-resume", 2);
  const std::string ckpt = (testing::temp_dir() / "accum-resume-3.pt").string();
  // checkpoint at step 3: a restart at step 2, the next at 4
  const ResumeRuns runs = expect_resume_reproduces(doc, 3, 6, ckpt);
  // weights, codebook and its EMA statistics bit for bit
  const auto a = runs.straight->model_state(), b = runs.resumed->model_state();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].second, b[i].second) << a[i].first;
  // the run's stored configuration carries K
  EXPECT_EQ(value_or_throw(read_checkpoint_info(ckpt)).config["train"]["grad_accumulation"], 2);
}

// ---------------------------------------------------------------- data-parallel runs

// a TCP port of 127.0.0.1 that was free a moment ago (the kernel's pick)
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
    return 0;
  ::close(fd);
  return ntohs(a.sin_port);
}

// gala-train on `doc` (written as YAML: JSON is YAML) in `world` processes at once, each
// with the torchrun-style environment `rendezvous` and RANK set, and `extra` arguments
// ("{rank}" replaced by the rank): every rank's exit code and output
std::vector<test_support::ToolRun> run_ranks(const json& doc, int world, const std::string& rendezvous,
                                             const std::string& extra = "") {
  const auto dir = testing::temp_dir() / ("ranks-" + std::to_string(::getpid()) + "-" + std::to_string(free_port()));
  std::filesystem::create_directories(dir);
  const auto yaml = dir / "config.yaml";
  std::ofstream(yaml) << doc.dump(2);
  std::string cmd;
  for (int r = 0; r < world; ++r) {
    const auto out = dir / ("rank" + std::to_string(r));
    std::string args = extra;
    for (size_t at; (at = args.find("{rank}")) != std::string::npos;) args.replace(at, 6, std::to_string(r));
    cmd += "(WORLD_SIZE=" + std::to_string(world) + " RANK=" + std::to_string(r) + " GALA_DIST_TIMEOUT_S=120 " +
           rendezvous + " " + GALA_TOOLS_DIR + "/gala-train " + yaml.string() + " --threads 1 -q " + args + " > " +
           out.string() + ".log 2>&1; echo $? > " + out.string() + ".rc) & ";
  }
  test_support::run_shell(cmd + "wait");
  auto runs = std::vector<test_support::ToolRun>(static_cast<size_t>(world));
  for (int r = 0; r < world; ++r) {
    const auto out = dir / ("rank" + std::to_string(r));
    runs[size_t(r)].out = value_or_throw(read_file((out.string() + ".log")));
    runs[size_t(r)].code = std::stoi(value_or_throw(read_file(out.string() + ".rc")));
  }
  return runs;
}

std::vector<json> log_lines(const std::string& run_dir) {
  std::vector<json> lines;
  std::ifstream in(run_dir + "/log.jsonl");
  for (std::string line; std::getline(in, line);) lines.push_back(json::parse(line));
  return lines;
}

// the state of a checkpoint (weights, codebooks and their EMA statistics)
std::vector<std::pair<std::string, std::vector<float>>> checkpoint_state(const json& doc, const std::string& ckpt) {
  auto t = make(doc);
  throw_if_error(t->resume(ckpt));
  return t->model_state();
}

// Two processes with a global batch of 8 take the steps of one process with batch 8. Rank
// r computes the gradient of its 4 pairs, so the 2-process step is the one-process step
// in 2 micro-batches (train.grad_accumulation 2) bit for bit: the same halves of the same
// pairs, the mean of two means, the EMA statistics and code histograms summed, the
// restarts drawn from every rank's encoder outputs; that step in 2 micro-batches agrees
// with the step in one batch to float rounding (GradAccumulationMatchesTheFullBatch).
// The run uses the accumulation test's configuration:
// dead-code restarts at steps 2 and 4 and a gradient clip that binds.
TEST(TrainerTest, TwoProcessesTakeTheStepsOfOneProcess) {
  json doc = accumulation_config("dp-two", 1);
  doc["train"]["steps"] = 4;
  doc["train"]["checkpoint_every"] = 2;
  const std::string run_dir = doc["output"];
  // rendezvous through a TCP store that rank 0 serves, as torchrun and srun jobs do
  const int port = free_port();
  ASSERT_GT(port, 0);
  // each rank bound to its own CPUs where there are two (the figures do not change)
  cpu_set_t cpus;
  CPU_ZERO(&cpus);
  const bool bind = ::sched_getaffinity(0, sizeof cpus, &cpus) == 0 && CPU_COUNT(&cpus) >= 2;
  const auto ranks =
      run_ranks(doc, 2, "MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port), bind ? "--bind-cores" : "");
  for (size_t r = 0; r < ranks.size(); ++r) ASSERT_EQ(ranks[r].code, 0) << "rank " << r << ": " << ranks[r].out;
  const auto logged = log_lines(run_dir);
  ASSERT_EQ(logged.size(), 4u);  // rank 0's lines only, once each

  auto accumulated = make(accumulation_config("dp-k2", 2));
  int restarts = 0;
  for (int i = 0; i < 4; ++i) {
    const StepStats a = value_or_throw(accumulated->step());
    const json& d = logged[size_t(i)];
    EXPECT_EQ(d["step"], i + 1);
    EXPECT_EQ(d["loss"].get<double>(), a.loss) << "step " << i + 1;
    EXPECT_EQ(d["grad_norm"].get<double>(), a.grad_norm) << "step " << i + 1;
    EXPECT_EQ(d["rec_forward"].get<double>(), a.rec_forward) << "step " << i + 1;
    EXPECT_EQ(d["codes_used"].get<int>(), a.codes_used) << "step " << i + 1;
    EXPECT_EQ(d["perplexity"].get<double>(), a.perplexity) << "step " << i + 1;
    EXPECT_EQ(d["dead_code_restarts"].get<int>(), a.dead_restarts) << "step " << i + 1;
    // the whole step's pairs per embodiment (both ranks' halves)
    const auto embodiments = d["embodiments"].get<std::map<std::string, int>>();
    EXPECT_EQ(embodiments, a.embodiments) << "step " << i + 1;
    // the step's time in its collectives: some, not all of it; none in one process
    EXPECT_GT(d["comm_share"].get<double>(), 0.0) << "step " << i + 1;
    EXPECT_LT(d["comm_share"].get<double>(), 1.0) << "step " << i + 1;
    EXPECT_EQ(a.comm_s, 0.0);
    restarts += a.dead_restarts;
  }
  EXPECT_GT(restarts, 0);  // the restarts drew from both ranks' rows
  const auto state = checkpoint_state(doc, run_dir + "/checkpoints/final.pt");
  const auto want = accumulated->model_state();
  ASSERT_EQ(state.size(), want.size());
  for (size_t i = 0; i < state.size(); ++i) EXPECT_EQ(state[i].second, want[i].second) << state[i].first;

  // resumed in one process (with the same pairs per step: 2 micro-batches) from the
  // 2-process checkpoint of step 2, the run continues with the same losses
  auto one = make(accumulation_config("dp-resumed", 2));
  throw_if_error(one->resume(run_dir + "/checkpoints/step-00000002.pt"));
  for (int i = 2; i < 4; ++i)
    EXPECT_EQ(value_or_throw(one->step()).loss, logged[size_t(i)]["loss"].get<double>()) << "step " << i + 1;
}

TEST(TrainerTest, DataParallelErrorsNameTheCause) {
  // the step's pairs must split evenly over the ranks and their micro-batches (checked
  // before joining the job)
  json doc = accumulation_config("dp-odd", 1);
  doc["train"]["batch_size"] = 6;
  const auto cfg = value_or_throw(config_from_json(doc, "test.yaml"));
  const auto r = Trainer::create(cfg, DistributedOptions{.rank = 0, .world_size = 4, .file_store = "unused"});
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/train/batch_size");
  EXPECT_NE(r.status().message().find("not divisible by 4 processes"), std::string::npos) << r.status().message();

  // ranks started with different configurations fail, all of them, saying so
  json ok = accumulation_config("dp-disagree", 1);
  ok["train"]["steps"] = 2;
  const auto store = (testing::temp_dir() / ("store-" + std::to_string(::getpid()))).string();
  const auto ranks = run_ranks(ok, 2, "GALA_DIST_FILE=" + store, "--set seed={rank}");
  for (size_t k = 0; k < ranks.size(); ++k) {
    EXPECT_EQ(ranks[k].code, 1) << ranks[k].out;
    EXPECT_NE(ranks[k].out.find("rank 1 has another configuration than rank 0"), std::string::npos) << ranks[k].out;
  }
}

// train.precision bf16: the forward pass in bfloat16 (about 3 significant digits) with the
// distances in float32 follows the float32 run closely; it is not the float32 run (the
// autocast is on); weights stay float32 and a checkpoint encodes as it trained
TEST(TrainerTest, Bf16AutocastStaysCloseToFloat32) {
  json doc = testing::tiny_config((testing::temp_dir() / "prec-fp32").string());
  auto fp32 = make(doc);
  doc["train"]["precision"] = "bf16";
  doc["output"] = (testing::temp_dir() / "prec-bf16").string();
  auto bf16 = make(doc);
  for (int i = 0; i < 6; ++i) {
    const StepStats a = value_or_throw(fp32->step()), b = value_or_throw(bf16->step());
    RecordProperty("loss_fp32_" + std::to_string(i + 1), std::to_string(a.loss));
    RecordProperty("loss_bf16_" + std::to_string(i + 1), std::to_string(b.loss));
    EXPECT_TRUE(std::isfinite(b.loss));
    if (i == 0) {
      EXPECT_NE(b.loss, a.loss);  // bfloat16 products ran
      EXPECT_NEAR(b.rec_forward, a.rec_forward, 0.02 * a.rec_forward);
      // the code search is float32 on bfloat16 encoder outputs: a row near a tie may take
      // the neighbouring code (measured: 13 codes in float32, 12 or 13 in bfloat16)
      EXPECT_NEAR(b.codes_used, a.codes_used, 2);
    }
    // measured: within 0.01 % at step 1, 8 % at most over six steps
    EXPECT_NEAR(b.loss, a.loss, 0.15 * a.loss) << "step " << i + 1;
  }
  const std::string ckpt = (testing::temp_dir() / "prec-bf16.pt").string();
  throw_if_error(bf16->save_checkpoint(ckpt));
  EXPECT_EQ(value_or_throw(read_checkpoint_info(ckpt)).config["train"]["precision"], "bf16");
  for (const auto& [name, values] : bf16->model_state())
    for (const float v : values) ASSERT_TRUE(std::isfinite(v)) << name;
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
  ASSERT_EQ(value_or_throw(encode_dataset(ckpt, testing::dataset_dir(), o)), std::vector<std::string>{out});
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
  EXPECT_EQ(codes.description["branch"], "geometric");
  // the post-quantisation vectors travel with the codes (probe and retrieval features)
  const auto enc = value_or_throw(LatentEncoder::load(ckpt, 1));
  const auto book = enc->codebook();
  ASSERT_EQ(codes.description["code_dim"], 8);
  ASSERT_EQ(codes.description["codebook"].size(), 16u);
  for (size_t k = 0; k < 16; ++k)
    for (size_t j = 0; j < 8; ++j) EXPECT_EQ(codes.description["codebook"][k][j].get<float>(), book[k * 8 + j]);
  // the same model gives the same file
  const std::string again = (testing::temp_dir() / "codes2.glc").string();
  o.output = again;
  ASSERT_TRUE(encode_dataset(ckpt, testing::dataset_dir(), o).is_ok());
  EXPECT_EQ(value_or_throw(pairs::read_latent_codes(again)).codes, codes.codes);
}

TEST(TrainerTest, VisualBranchOverfitsTheImageChange) {
  // one closing gripper, 10 frames, goal = start + 4: six pairs, every batch all six
  json doc = testing::tiny_visual_config((testing::temp_dir() / "visual-overfit").string());
  doc["data"]["dataset"] = testing::visual_dataset_dir("ds-visual-one", 1, 0, 10);
  doc["data"]["interval"] = {{"unit", "frames"}, {"min", 4}, {"max", 4}};
  doc["data"]["augment"] = {{"enabled", false}};
  doc["data"]["pairs_per_epoch"] = 6;
  doc["train"]["batch_size"] = 6;
  doc["train"]["learning_rate"] = 0.005;
  doc["model"]["visual"]["width"] = 16;
  auto t = make(doc);
  std::vector<StepStats> stats;
  // 500 steps: the loss plateaus near 0.005 for a while before dead-code restarts spread
  // the codes (around step 300 on one CPU, 350 on another); by 500 it is ~0.001 on both
  for (int i = 0; i < 500; ++i) stats.push_back(value_or_throw(t->step()));
  double last = 0;
  for (size_t i = 490; i < 500; ++i) last += stats[i].image_rec_forward / 10;
  const double first = stats[0].image_rec_forward;
  EXPECT_GT(first, 0.0);  // the images change: the gripper closes in view
  EXPECT_LT(last, first / 10) << "first " << first << " last " << last;
  EXPECT_GT(stats.back().image_rec_backward, 0.0);  // bidirectional: the reversed pair too
  EXPECT_GT(stats.back().visual_codes_used, 0);
  EXPECT_LE(stats.back().visual_usage, 1.0);
  EXPECT_GT(stats.back().visual_codebook_loss, 0.0);
  EXPECT_GT(stats.back().rec_forward, 0.0);  // the geometric branch trains alongside
  const json j = stats.back().to_json();
  EXPECT_TRUE(j.contains("image_rec_forward"));
  EXPECT_TRUE(j.contains("rec_forward"));
  RecordProperty("first_image_rec", std::to_string(first));
  RecordProperty("last_image_rec", std::to_string(last));
}

TEST(TrainerTest, VisualBranchTrainsOnAPairFileWithImages) {
  const json base = testing::tiny_visual_config((testing::temp_dir() / "visual-fixed").string());
  const auto ds = value_or_throw(shard::Dataset::open(base["data"]["dataset"].get<std::string>()));
  pairs::SamplerOptions so;
  so.num_points = 64;
  so.camera = "synthetic_cam";
  so.image_size = 32;
  const auto sampler = value_or_throw(pairs::PairSampler::create(ds, so));
  const std::string path = (testing::temp_dir() / "visual-fixed.gpairs").string();
  ASSERT_TRUE(pairs::write_pair_file(path, value_or_throw(pairs::sample_pair_set(sampler, 0, 16))).is_ok());
  json doc = base;
  doc["data"].erase("dataset");
  doc["data"].erase("camera");
  doc["data"]["fixed_pairs"] = path;
  auto t = make(doc);
  const StepStats s = value_or_throw(t->step());
  EXPECT_GT(s.image_rec_forward, 0.0);
  EXPECT_GT(s.rec_forward, 0.0);
  // encoding a dataset needs the camera named: the configuration has none
  const std::string ckpt = (testing::temp_dir() / "visual-fixed.pt").string();
  ASSERT_TRUE(t->save_checkpoint(ckpt).is_ok());
  EncodeOptions eo;
  eo.output = (testing::temp_dir() / "visual-fixed.glc").string();
  eo.threads = 1;
  eo.quiet = true;
  const std::string dataset = base["data"]["dataset"].get<std::string>();
  EXPECT_EQ(encode_dataset(ckpt, dataset, eo).status().where().field, "camera");
  eo.camera = "synthetic_cam";
  EXPECT_EQ(value_or_throw(encode_dataset(ckpt, dataset, eo)).size(), 2u);
  // the images must match the model's size; a file without images is refused
  doc["data"]["image_size"] = 16;
  auto wrong = Trainer::create(value_or_throw(config_from_json(doc, "t.yaml")));
  ASSERT_FALSE(wrong.is_ok());
  EXPECT_EQ(wrong.status().where().field, "/data/image_size");
  so.camera.clear();
  const std::string plain = (testing::temp_dir() / "visual-fixed-plain.gpairs").string();
  ASSERT_TRUE(pairs::write_pair_file(plain, value_or_throw(pairs::sample_pair_set(
                                                value_or_throw(pairs::PairSampler::create(ds, so)), 0, 4)))
                  .is_ok());
  doc["data"]["image_size"] = 32;
  doc["data"]["fixed_pairs"] = plain;
  auto none = Trainer::create(value_or_throw(config_from_json(doc, "t.yaml")));
  ASSERT_FALSE(none.is_ok());
  EXPECT_NE(none.status().message().find("gala-pairs --camera"), std::string::npos);
}

TEST(TrainerTest, ImageOnlyAblationHasNoGeometricBranch) {
  json doc = testing::tiny_visual_config((testing::temp_dir() / "image-only").string());
  doc["model"]["point_clouds"] = false;
  auto t = make(doc);
  auto full = make(testing::tiny_visual_config((testing::temp_dir() / "image-only").string()));
  EXPECT_LT(t->num_parameters(), full->num_parameters());
  const StepStats s = value_or_throw(t->step());
  EXPECT_EQ(s.rec_forward, 0.0);
  EXPECT_GT(s.image_rec_forward, 0.0);
  EXPECT_FALSE(s.to_json().contains("rec_forward"));
  const std::string ckpt = (testing::temp_dir() / "image-only.pt").string();
  ASSERT_TRUE(t->save_checkpoint(ckpt).is_ok());
  const auto enc = value_or_throw(LatentEncoder::load(ckpt, 1));
  EXPECT_FALSE(enc->has_geometric());
  EXPECT_EQ(enc->codes_per_pair(), 0);
  EXPECT_EQ(enc->visual_codes_per_pair(), 2);
  EncodeOptions o;
  o.horizon = 5;
  o.output = (testing::temp_dir() / "image-only.glc").string();
  o.threads = 1;
  o.quiet = true;
  const auto paths = value_or_throw(encode_dataset(ckpt, doc["data"]["dataset"].get<std::string>(), o));
  ASSERT_EQ(paths, std::vector<std::string>{(testing::temp_dir() / "image-only.visual.glc").string()});
  EXPECT_EQ(value_or_throw(pairs::read_latent_codes(paths[0])).description["branch"], "visual");
}

TEST(TrainerTest, EncodeWritesGeometricAndVisualSidecars) {
  const json doc = testing::tiny_visual_config((testing::temp_dir() / "visual-encode").string());
  auto t = make(doc);
  run_steps(*t, 3);
  const std::string ckpt = (testing::temp_dir() / "visual-encode.pt").string();
  ASSERT_TRUE(t->save_checkpoint(ckpt).is_ok());
  EncodeOptions o;
  o.horizon = 5;
  o.output = (testing::temp_dir() / "both.glc").string();
  o.batch_size = 7;  // batches that straddle episodes
  o.threads = 1;
  o.quiet = true;
  const std::string ds = doc["data"]["dataset"].get<std::string>();
  const auto paths = value_or_throw(encode_dataset(ckpt, ds, o));
  ASSERT_EQ(paths.size(), 2u);
  EXPECT_EQ(paths[1], (testing::temp_dir() / "both.visual.glc").string());
  const auto geo = value_or_throw(pairs::read_latent_codes(paths[0]));
  const auto vis = value_or_throw(pairs::read_latent_codes(paths[1]));
  EXPECT_EQ(vis.description["branch"], "visual");
  EXPECT_EQ(vis.description["camera"], "synthetic_cam");
  EXPECT_EQ(vis.codes_per_frame, 2);
  EXPECT_EQ(vis.codebook_size, 16);
  ASSERT_EQ(vis.episode_ids, geo.episode_ids);
  const auto enc = value_or_throw(LatentEncoder::load(ckpt, 1));
  const auto book = enc->visual_codebook();
  ASSERT_EQ(vis.description["codebook"].size(), 16u);
  EXPECT_EQ(vis.description["codebook"][3][5].get<float>(), book[3 * 8 + 5]);
  for (size_t e = 0; e < vis.episode_ids.size(); ++e) {
    for (int f = 0; f < vis.episode_frames[e]; ++f) {
      // a pair exists for both branches or for neither
      EXPECT_EQ(vis.at(e, f)[0] == pairs::kNoCode, geo.at(e, f)[0] == pairs::kNoCode) << e << " " << f;
      if (vis.at(e, f)[0] != pairs::kNoCode) {
        EXPECT_GE(vis.at(e, f)[1], 0);
        EXPECT_LT(vis.at(e, f)[1], 16);
      }
    }
  }
  // a batch from the sampler encodes to the same codes as the file's rows
  const auto dataset = value_or_throw(shard::Dataset::open(ds));
  pairs::SamplerOptions so = enc->config().data.sampler;
  so.augment = false;
  so.interval = {pairs::IntervalUnit::kFrames, 5, 5};
  so.num_points = enc->num_points();
  const auto sampler = value_or_throw(pairs::PairSampler::create(dataset, so));
  pairs::PairBatch b;
  sampler.prepare_batch(1, &b);
  ASSERT_TRUE(sampler.fill_spec({.episode = 2, .start_frame = 3, .goal_frame = 8}, false, 3, 2, &b, 0).is_ok());
  const PairCodes c = value_or_throw(enc->encode(b));
  EXPECT_EQ(c.visual, (std::vector<int32_t>{vis.at(2, 3)[0], vis.at(2, 3)[1]}));
  EXPECT_EQ(c.geometric, (std::vector<int32_t>{geo.at(2, 3)[0], geo.at(2, 3)[1]}));
}

// gala-encode --annotations: one feature row per distinct annotated transition, any span,
// the codebook rows of exactly the codes a batch of that pair encodes to; a transition of
// span H gives the dense sidecar's codes at its start
TEST(TrainerTest, EncodeTransitionsWritesTheLatentOfEachAnnotatedPair) {
  const json doc = testing::tiny_visual_config((testing::temp_dir() / "transitions").string());
  auto t = make(doc);
  run_steps(*t, 3);
  const std::string ckpt = (testing::temp_dir() / "transitions.pt").string();
  ASSERT_TRUE(t->save_checkpoint(ckpt).is_ok());
  const std::string ds = doc["data"]["dataset"].get<std::string>();
  const auto dataset = value_or_throw(shard::Dataset::open(ds));
  const std::string ep1 = value_or_throw(dataset.episode(1)).id(), ep2 = value_or_throw(dataset.episode(2)).id();
  const std::string ann = (testing::temp_dir() / "transitions.jsonl").string();
  ASSERT_TRUE(write_file_atomic(ann, "{\"episode\": \"" + ep2 + "\", \"start\": 3, \"goal\": 8, \"label\": \"grasp\"}\n"
                                     "\n"
                                     "{\"episode\": \"" + ep1 + "\", \"start\": 0, \"goal\": 11, \"label\": \"hold\"}\n"
                                     "{\"episode\": \"" + ep2 + "\", \"start\": 3, \"goal\": 8, \"label\": \"again\"}\n"
                                     "{\"episode\": \"" + ep1 + "\", \"start\": 2, \"label\": \"no goal: s + H\"}\n")
                  .is_ok());
  EncodeOptions o;
  o.horizon = 5;
  o.threads = 1;
  o.quiet = true;
  o.batch_size = 2;  // two batches
  o.annotations = ann;
  o.output = (testing::temp_dir() / "transitions.glf").string();
  const auto paths = value_or_throw(encode_transitions(ckpt, ds, o));
  ASSERT_EQ(paths, (std::vector<std::string>{o.output, (testing::temp_dir() / "transitions.visual.glf").string()}));
  const auto geo = value_or_throw(pairs::read_features(paths[0]));
  const auto vis = value_or_throw(pairs::read_features(paths[1]));
  EXPECT_EQ(geo.description["branch"], "geometric");
  EXPECT_EQ(vis.description["branch"], "visual");
  ASSERT_EQ(geo.keys.size(), 3u);  // the repeated transition once
  const auto enc = value_or_throw(LatentEncoder::load(ckpt, 1));
  ASSERT_EQ(geo.dim, enc->codes_per_pair() * 8);
  ASSERT_EQ(vis.dim, enc->visual_codes_per_pair() * 8);
  // the rows are the codebook rows of the codes of exactly that pair
  pairs::SamplerOptions so = enc->config().data.sampler;
  so.augment = false;
  so.interval = {pairs::IntervalUnit::kFrames, 5, 5};
  so.num_points = enc->num_points();
  const auto sampler = value_or_throw(pairs::PairSampler::create(dataset, so));
  const pairs::FeatureIndex gi(geo), vi(vis);
  const auto book = enc->codebook(), vbook = enc->visual_codebook();
  const struct { int64_t e; int s, g; } cases[] = {{2, 3, 8}, {1, 0, 11}, {1, 2, 7}};
  for (const auto& c : cases) {
    pairs::PairBatch b;
    sampler.prepare_batch(1, &b);
    ASSERT_TRUE(sampler.fill_spec({.episode = c.e, .start_frame = c.s, .goal_frame = c.g}, false, c.s, c.e, &b, 0)
                    .is_ok());
    const PairCodes codes = value_or_throw(enc->encode(b));
    const std::string id = sampler.episode_id(c.e);
    const int64_t gr = gi.find(id, c.s, c.g), vr = vi.find(id, c.s, c.g);
    ASSERT_GE(gr, 0) << id << " " << c.s << "→" << c.g;
    ASSERT_GE(vr, 0);
    for (size_t k = 0; k < codes.geometric.size(); ++k)
      for (int j = 0; j < 8; ++j) EXPECT_EQ(gi.row(gr)[k * 8 + j], book[size_t(codes.geometric[k]) * 8 + j]);
    for (size_t k = 0; k < codes.visual.size(); ++k)
      for (int j = 0; j < 8; ++j) EXPECT_EQ(vi.row(vr)[k * 8 + j], vbook[size_t(codes.visual[k]) * 8 + j]);
  }
  // errors name the file and the line
  const auto fails = [&](const std::string& line) {
    ASSERT_TRUE(write_file_atomic(ann, "{\"episode\": \"" + ep1 + "\", \"start\": 0, \"goal\": 4}\n" + line + "\n")
                    .is_ok());
    const auto r = encode_transitions(ckpt, ds, o);
    ASSERT_FALSE(r.is_ok()) << line;
    EXPECT_NE(r.status().to_string().find("line 2"), std::string::npos) << r.status().to_string();
    EXPECT_NE(r.status().to_string().find(ann), std::string::npos) << r.status().to_string();
  };
  fails("{\"episode\": \"nope\", \"start\": 0, \"goal\": 4}");
  fails("{\"episode\": \"" + ep1 + "\", \"start\": 5, \"goal\": 5}");
  fails("{\"episode\": \"" + ep1 + "\", \"start\": 0, \"goal\": 400}");
  fails("{\"start\": 0}");
  fails("not json");
}

TEST(TrainerTest, TorchScriptImageEncoderReplacesTheBuiltInCnn) {
  const std::string script = (testing::temp_dir() / "image-encoder.pt").string();
  write_example_torchscript_image_encoder(script);
  json doc = testing::tiny_visual_config((testing::temp_dir() / "image-script").string());
  doc["model"]["visual"]["torchscript"] = script;
  auto t = make(doc);
  auto builtin = make(testing::tiny_visual_config((testing::temp_dir() / "image-script").string()));
  EXPECT_LT(t->num_parameters(), builtin->num_parameters());  // the frozen encoder adds none
  const StepStats s = value_or_throw(t->step());
  EXPECT_GT(s.image_rec_forward, 0.0);
  const std::string ckpt = (testing::temp_dir() / "image-script.pt").string();
  ASSERT_TRUE(t->save_checkpoint(ckpt).is_ok());
  EXPECT_TRUE(LatentEncoder::load(ckpt, 1).is_ok());
  doc["model"]["visual"]["torchscript"] = "/nonexistent/image-encoder.pt";
  const auto bad = Trainer::create(value_or_throw(config_from_json(doc, "test.yaml")));
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().where().field, "/model");
}

TEST(TrainerTest, VisualBranchConfigurationErrorsNameTheKey) {
  json doc = testing::tiny_visual_config((testing::temp_dir() / "visual-errors").string());
  doc["data"].erase("camera");
  EXPECT_EQ(config_from_json(doc, "t.yaml").status().where().field, "/data/camera");
  json no_branch = testing::tiny_config((testing::temp_dir() / "visual-errors").string());
  no_branch["model"]["point_clouds"] = false;
  EXPECT_EQ(config_from_json(no_branch, "t.yaml").status().where().field, "/model/point_clouds");
  json odd = testing::tiny_visual_config((testing::temp_dir() / "visual-errors").string());
  odd["data"]["image_size"] = 36;  // not a multiple of 8
  EXPECT_EQ(config_from_json(odd, "t.yaml").status().where().field, "/data/image_size");
  // a camera the dataset does not have
  json unknown = testing::tiny_visual_config((testing::temp_dir() / "visual-errors").string());
  unknown["data"]["camera"] = "exterior_1_left";
  const auto r = Trainer::create(value_or_throw(config_from_json(unknown, "t.yaml")));
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().field, "/data/camera");
}

TEST(TrainerTest, ResumeWithImagesAndTwoThreadsReproducesTheLosses) {
  json doc = testing::tiny_visual_config((testing::temp_dir() / "resume-visual").string());
  doc["threads"] = 2;
  doc["data"]["loader_threads"] = 2;
  doc["data"]["reverse_probability"] = 0.5;
  const std::string ckpt = (testing::temp_dir() / "resume-visual-3.pt").string();
  expect_resume_reproduces(doc, 3, 6, ckpt);
  EXPECT_EQ(value_or_throw(read_checkpoint_info(ckpt)).image_size, 32);
}

}  // namespace
}  // namespace gala::train
