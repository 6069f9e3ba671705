// gala-train and gala-encode run as programs: exit codes (0 ok, 1 failure,
// 2 usage), messages naming the bad key, files written.
#include "tool_run.h"
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>

#include "core/file.h"
#include "pairs/latent_codes.h"
#include "test_util.h"

namespace gala::train {
namespace {

namespace fs = std::filesystem;

using gala::test_support::ToolRun;
inline ToolRun run(const std::string& args) { return gala::test_support::run_tool(args); }

std::string write_yaml(const std::string& name, const std::string& text) {
  const std::string path = (testing::temp_dir() / name).string();
  std::ofstream(path) << text;
  return path;
}

const char* kTinyYaml = R"(seed: 5
threads: 1
data:
  interval: {unit: frames, min: 2, max: 6}
  num_points: 32
model:
  encoder: {centroids: 4, neighbours: 8, width: 16}
  dim: 16
  heads: 2
  layers: 1
  latent_tokens: 2
  code_dim: 8
  codebook_size: 8
  decoder_width: 16
train:
  steps: 4
  batch_size: 4
  log_every: 2
  checkpoint_every: 2
)";

TEST(CliTest, TrainWritesLogAndCheckpointsThenEncodeWritesCodes) {
  const std::string cfg = write_yaml("tiny.yaml", kTinyYaml);
  const std::string out = (testing::temp_dir() / "cli-run").string();
  ToolRun r = run("gala-train " + cfg + " --dataset " + testing::dataset_dir() + " --output " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("gala-train: step 4: loss"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(out + "/checkpoints/step-00000002.pt"));
  EXPECT_TRUE(fs::exists(out + "/checkpoints/final.pt"));
  std::ifstream log(out + "/log.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(log, line)) {
    const auto j = nlohmann::json::parse(line);
    for (const char* key : {"loss", "rec_forward", "rec_backward", "commitment", "perplexity", "codebook_usage",
                            "dead_code_restarts", "pairs_per_s", "data_wait_share"})
      EXPECT_TRUE(j.contains(key)) << key;
    ++lines;
  }
  EXPECT_EQ(lines, 4);

  // resume from step 2 to 6 steps appends to the log
  r = run("gala-train -q " + cfg + " --dataset " + testing::dataset_dir() + " --output " + out +
          " --steps 6 --resume " + out + "/checkpoints/step-00000002.pt");
  ASSERT_EQ(r.code, 0) << r.out;
  // ... and replaces the interrupted run's lines after step 2: steps 1..6 once each
  std::ifstream log2(out + "/log.jsonl");
  std::vector<int> steps;
  while (std::getline(log2, line)) steps.push_back(nlohmann::json::parse(line)["step"].get<int>());
  EXPECT_EQ(steps, (std::vector<int>{1, 2, 3, 4, 5, 6}));

  const std::string codes = (testing::temp_dir() / "cli.glc").string();
  r = run("gala-encode -q " + out + "/checkpoints/final.pt " + testing::dataset_dir() + " --horizon 3 -o " + codes);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto c = value_or_throw(pairs::read_latent_codes(codes));
  EXPECT_EQ(c.horizon, 3);
  EXPECT_EQ(c.description["checkpoint_step"], 6);
  // the default path is next to the shards
  r = run("gala-encode -q " + out + "/checkpoints/final.pt " + testing::dataset_dir() + " --horizon 3");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(testing::dataset_dir() + "/latent-codes-h3.glc"));
}

TEST(CliTest, BadConfigExitsOneNamingTheKey) {
  const std::string cfg = write_yaml("bad.yaml", std::string(kTinyYaml) + "  lerning_rate: 0.1\n");
  ToolRun r = run("gala-train " + cfg + " --dataset " + testing::dataset_dir() + " --output /tmp/none");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("gala-train: error: invalid training configuration: /train"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("lerning_rate"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(cfg), std::string::npos) << r.out;

  const std::string typed = write_yaml("typed.yaml", "model:\n  codebook_size: many\n");
  r = run("gala-train " + typed + " --dataset " + testing::dataset_dir());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("/model/codebook_size"), std::string::npos) << r.out;
}

TEST(CliTest, UsageErrorsExitTwo) {
  EXPECT_EQ(run("gala-train").code, 2);
  EXPECT_EQ(run("gala-train x.yaml --device tpu").code, 2);
  EXPECT_EQ(run("gala-encode only-one-arg").code, 2);
}

TEST(CliTest, MissingFilesExitOne) {
  ToolRun r = run("gala-train /nonexistent/c.yaml");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("gala-train: error: "), std::string::npos) << r.out;
  r = run("gala-encode /nonexistent.pt " + testing::dataset_dir());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("checkpoint does not exist"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace gala::train
