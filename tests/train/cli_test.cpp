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
                            "dead_code_restarts", "pairs_per_s", "data_wait_share", "comm_share", "embodiments"})
      EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_FALSE(j.contains("datasets"));  // only a mixture counts pairs per dataset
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

// A mixture with paths relative to the YAML file: every log line counts the step's pairs
// per dataset and per embodiment, each summing to train.batch_size; --dataset replaces
// the mixture.
TEST(CliTest, MixtureLogsPairCountsPerDatasetAndEmbodiment) {
  testing::example_dir("cli-grippers", 2, 0, 41);
  testing::example_dir("cli-hands", 0, 2, 42);
  // the data section of kTinyYaml with the mixture added
  std::string text = kTinyYaml;
  text.replace(text.find("data:\n"), 6,
               "data:\n  datasets:\n    - {path: cli-grippers, weight: 3, name: robots}\n"
               "    - {path: ./cli-hands/, weight: 1, interval: {min: 3, max: 5, unit: frames}}\n");
  const std::string mix = write_yaml("mixture.yaml", text);
  const std::string out = (testing::temp_dir() / "cli-mixture").string();
  ToolRun r = run("gala-train -q " + mix + " --output " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream log(out + "/log.jsonl");
  std::string line;
  int lines = 0, robots = 0;
  while (std::getline(log, line)) {
    const auto j = nlohmann::json::parse(line);
    ASSERT_TRUE(j.contains("datasets")) << line;
    ASSERT_TRUE(j.contains("embodiments")) << line;
    int sum = 0, embodied = 0;
    for (const auto& [name, n] : j["datasets"].items()) {
      EXPECT_TRUE(name == "robots" || name == "cli-hands") << name;
      sum += n.get<int>();
    }
    for (const auto& [name, n] : j["embodiments"].items()) embodied += n.get<int>();
    EXPECT_EQ(sum, 4) << line;
    EXPECT_EQ(embodied, 4) << line;
    robots += j["datasets"].value("robots", 0);
    EXPECT_EQ(j["datasets"].value("robots", 0), j["embodiments"].value("synthetic_gripper", 0)) << line;
    ++lines;
  }
  EXPECT_EQ(lines, 4);
  EXPECT_GT(robots, 0);
  // --dataset replaces the mixture: no dataset counts
  r = run("gala-train -q " + mix + " --dataset " + testing::dataset_dir() + " --output " + out + "-single --steps 1");
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream single(out + "-single/log.jsonl");
  ASSERT_TRUE(std::getline(single, line));
  EXPECT_FALSE(nlohmann::json::parse(line).contains("datasets")) << line;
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
