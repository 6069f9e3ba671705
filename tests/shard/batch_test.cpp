// Batch conversion: --part jobs write the same bytes as one job, bad inputs are skipped
// and named, finished groups are not redone, and the merge names missing groups.
#include "shard/batch.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <thread>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/file.h"
#include "shard/reader.h"
#include "shard/synthetic.h"

namespace gala::shard {
namespace {

namespace fs = std::filesystem;

class BatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("gala_batch_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "raw");
    for (int i = 0; i < 7; ++i) {  // seven raw "episodes": text files holding a seed
      const auto p = dir_ / "raw" / ("ep" + std::to_string(i) + ".txt");
      std::ofstream(p) << (i == 4 ? "bad" : std::to_string(100 + i));
      inputs_.push_back(p.string());
    }
  }
  void TearDown() override { fs::remove_all(dir_); }

  ConvertFn converter() {
    return [this](const std::string& input, int64_t) -> Result<std::vector<Episode>> {
      calls_.fetch_add(1);
      const std::string text = *read_file(input);
      if (text == "bad")
        return invalid_argument("joint 'finger_joint' is NaN", {.frame = 3, .field = "gripper_position"});
      const uint64_t seed = std::stoull(text);
      return std::vector<Episode>{synthetic_gripper_episode(fs::path(input).stem().string(),
                                                            {.seed = seed, .num_frames = 6, .num_points = 64})};
    };
  }
  BatchOptions options(int part = 0, int parts = 1) const {
    BatchOptions o;
    o.part_index = part;
    o.part_count = parts;
    o.inputs_per_group = 2;
    o.threads = 2;
    o.progress.quiet = true;
    return o;
  }
  static std::map<std::string, std::string> files(const fs::path& d) {
    std::map<std::string, std::string> out;
    for (const auto& e : fs::directory_iterator(d)) out[e.path().filename().string()] = *read_file(e.path().string());
    return out;
  }

  fs::path dir_;
  std::vector<std::string> inputs_;
  std::atomic<int> calls_{0};
};

TEST_F(BatchTest, PartsWriteTheSameBytesAsOneJob) {
  const std::string one = (dir_ / "one").string(), three = (dir_ / "three").string();
  auto r = run_batch(inputs_, one, converter(), options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  EXPECT_EQ(r->groups_written, 4);
  ASSERT_TRUE(finalize_batch(one).is_ok());
  for (int part = 2; part >= 0; --part) {  // any order
    auto p = run_batch(inputs_, three, converter(), options(part, 3));
    ASSERT_TRUE(p.is_ok()) << p.status().to_string();
  }
  auto m = finalize_batch(three);
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  EXPECT_EQ(files(one), files(three));
  EXPECT_EQ(m->episodes.size(), 6u);  // seven inputs, one bad
  auto d = Dataset::open(three);
  ASSERT_TRUE(d.is_ok()) << d.status().to_string();
  EXPECT_EQ(d->num_episodes(), 6);
}

TEST_F(BatchTest, BadInputIsReportedWithItsPathAndSkipped) {
  auto r = run_batch(inputs_, (dir_ / "out").string(), converter(), options());
  ASSERT_TRUE(r.is_ok());
  ASSERT_EQ(r->failures.size(), 1u);
  EXPECT_EQ(r->failures[0].input, inputs_[4]);
  const std::string msg = r->failures[0].status.to_string();
  EXPECT_NE(msg.find("ep4.txt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("frame 3"), std::string::npos) << msg;
  EXPECT_EQ(r->converted, 6);
  // the neighbour in the same group is intact
  auto d = Dataset::open_shards({(dir_ / "out" / "shard-00002-00000.gshard").string()});
  ASSERT_TRUE(d.is_ok()) << d.status().to_string();
  EXPECT_EQ(d->num_episodes(), 1);
  EXPECT_EQ(d->shard(0).entry(0).episode_id, "ep5");
}

TEST_F(BatchTest, StopOnErrorStopsAtTheBadInput) {
  BatchOptions o = options();
  o.stop_on_error = true;
  auto r = run_batch(inputs_, (dir_ / "out").string(), converter(), o);
  ASSERT_FALSE(r.is_ok());
  EXPECT_EQ(r.status().where().path, inputs_[4]);
}

TEST_F(BatchTest, RerunSkipsFinishedGroupsAndRedoesUnfinishedOnes) {
  const std::string out = (dir_ / "out").string();
  ASSERT_TRUE(run_batch(inputs_, out, converter(), options()).is_ok());
  const auto before = files(out);
  calls_ = 0;
  auto again = run_batch(inputs_, out, converter(), options());
  ASSERT_TRUE(again.is_ok());
  EXPECT_EQ(calls_.load(), 2);  // only group 2, whose input ep4 failed, is tried again
  EXPECT_EQ(again->groups_resumed, 3);
  // a job killed while writing group 1 leaves no fragment (and maybe a temporary)
  fs::remove(fs::path(out) / group_manifest_name("shard", 1));
  std::ofstream(fs::path(out) / "shard-00001-00000.gshard.tmp-99-0") << "partial";
  calls_ = 0;
  auto resumed = run_batch(inputs_, out, converter(), options());
  ASSERT_TRUE(resumed.is_ok());
  EXPECT_EQ(calls_.load(), 4);
  EXPECT_EQ(resumed->groups_written, 2);
  EXPECT_EQ(files(out), before);
}

TEST_F(BatchTest, ResumeRetriesAGroupWhoseInputFailedOnceTheInputIsFixed) {
  const std::string out = (dir_ / "out").string();
  auto first = run_batch(inputs_, out, converter(), options());
  ASSERT_TRUE(first.is_ok());
  ASSERT_EQ(first->failures.size(), 1u);
  EXPECT_TRUE(fs::exists(fs::path(out) / group_failures_name("shard", 2)));  // ep4 is in group 2
  auto failed = recorded_failures(out);
  ASSERT_TRUE(failed.is_ok());
  ASSERT_EQ(failed->size(), 1u);
  EXPECT_EQ((*failed)[0].input, inputs_[4]);
  // unchanged input: the group is tried again (and fails again); the others stay done
  calls_ = 0;
  auto again = run_batch(inputs_, out, converter(), options());
  ASSERT_TRUE(again.is_ok());
  EXPECT_EQ(calls_.load(), 2);
  EXPECT_EQ(again->groups_retried, 1);
  EXPECT_EQ(again->groups_resumed, 3);
  EXPECT_EQ(again->failures.size(), 1u);
  // the repaired input is converted on resume, without --no-resume
  std::ofstream(inputs_[4]) << "104";
  calls_ = 0;
  auto fixed = run_batch(inputs_, out, converter(), options());
  ASSERT_TRUE(fixed.is_ok());
  EXPECT_EQ(calls_.load(), 2);
  EXPECT_EQ(fixed->converted, 2);
  EXPECT_TRUE(fixed->failures.empty());
  EXPECT_FALSE(fs::exists(fs::path(out) / group_failures_name("shard", 2)));
  auto m = finalize_batch(out);
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  EXPECT_EQ(m->episodes.size(), 7u);
  // the same bytes as a fresh run over the repaired inputs
  const std::string fresh = (dir_ / "fresh").string();
  ASSERT_TRUE(run_batch(inputs_, fresh, converter(), options()).is_ok());
  ASSERT_TRUE(finalize_batch(fresh).is_ok());
  EXPECT_EQ(files(out), files(fresh));
}

TEST_F(BatchTest, EveryInputFailedWritesNoManifest) {
  std::vector<std::string> bad;
  for (int i = 0; i < 3; ++i) {
    const auto p = dir_ / "raw" / ("bad" + std::to_string(i) + ".txt");
    std::ofstream(p) << "bad";
    bad.push_back(p.string());
  }
  const std::string out = (dir_ / "out").string();
  auto r = run_batch(bad, out, converter(), options());
  ASSERT_TRUE(r.is_ok());
  EXPECT_EQ(r->failures.size(), 3u);
  auto m = finalize_batch(out);
  ASSERT_FALSE(m.is_ok());
  EXPECT_NE(m.status().message().find("no episode was converted"), std::string::npos) << m.status().to_string();
  EXPECT_FALSE(fs::exists(fs::path(out) / "manifest.json"));
}

// inputs whose text is "id NAME SEED" give episode NAME: two inputs may collide
ConvertFn named_converter() {
  return [](const std::string& input, int64_t) -> Result<std::vector<Episode>> {
    std::istringstream in(*read_file(input));
    std::string tag, id;
    uint64_t seed = 0;
    in >> tag >> id >> seed;
    Episode e = synthetic_gripper_episode(id, {.seed = seed, .num_frames = 6, .num_points = 64});
    e.source_path = input;  // as every converter records it
    return std::vector<Episode>{std::move(e)};
  };
}

TEST_F(BatchTest, DuplicateIdFailsTheLaterInputNamingTheFirstAndKeepsTheRest) {
  std::vector<std::string> in;
  for (const auto& [name, id] :
       std::vector<std::pair<std::string, std::string>>{{"a", "x"}, {"b", "y"}, {"c", "z"}, {"d", "x"}, {"e", "w"}}) {
    const auto p = dir_ / "raw" / (name + ".txt");
    std::ofstream(p) << "id " << id << " " << int(name[0]);
    in.push_back(p.string());
  }
  const std::string out = (dir_ / "out").string();
  auto r = run_batch(in, out, named_converter(), options());
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(r->failures.size(), 1u);
  EXPECT_EQ(r->failures[0].input, in[3]);
  EXPECT_EQ(r->failures[0].status.to_string(), "duplicate episode id 'x': input " + in[0] +
                                                   " (group 0) already gave it, " + in[3] + ", episode x, field id");
  EXPECT_EQ(r->converted, 4);
  auto m = finalize_batch(out);
  ASSERT_TRUE(m.is_ok()) << m.status().to_string();
  std::vector<std::string> ids;
  for (const auto& e : m->episodes) ids.push_back(e.id);
  EXPECT_EQ(ids, (std::vector<std::string>{"x", "y", "z", "w"}));

  // two parts do not see each other's groups: the merge sends the later group back,
  // naming both inputs, and its part run again gives the bytes of one job
  const std::string two = (dir_ / "two").string();
  ASSERT_TRUE(run_batch(in, two, named_converter(), options(1, 2)).is_ok());  // group 1 (c, d) first
  ASSERT_TRUE(run_batch(in, two, named_converter(), options(0, 2)).is_ok());
  auto merged = finalize_batch(two);
  ASSERT_FALSE(merged.is_ok());
  const std::string msg = merged.status().message();
  EXPECT_NE(msg.find("group 1: " + in[3] + ", duplicate episode id 'x': input " + in[0] + " (group 0) already gave it"),
            std::string::npos)
      << msg;
  EXPECT_FALSE(fs::exists(fs::path(two) / group_manifest_name("shard", 1)));
  EXPECT_TRUE(fs::exists(fs::path(two) / group_failures_name("shard", 1)));
  EXPECT_TRUE(fs::exists(fs::path(two) / group_manifest_name("shard", 0)));  // other groups are kept
  calls_ = 0;
  auto rerun = run_batch(in, two, named_converter(), options(1, 2));
  ASSERT_TRUE(rerun.is_ok());
  ASSERT_EQ(rerun->failures.size(), 1u);
  EXPECT_EQ(rerun->failures[0].input, in[3]);
  ASSERT_TRUE(finalize_batch(two).is_ok());
  EXPECT_EQ(files(out), files(two));
}

TEST_F(BatchTest, ConcurrentPartsLeaveEachOthersTemporariesAlone) {
  // a job of part 1 is writing group 1 while a job of part 0 starts in the same folder
  const std::string out = (dir_ / "out").string();
  fs::create_directories(out);
  const fs::path live = fs::path(out) / "shard-00001-00000.gshard.tmp-99999-0";
  std::ofstream(live) << "being written";
  ASSERT_TRUE(run_batch(inputs_, out, converter(), options(0, 2)).is_ok());
  EXPECT_TRUE(fs::exists(live));
  // the part that owns group 1 takes it as a killed job's leftover and converts the group
  ASSERT_TRUE(run_batch(inputs_, out, converter(), options(1, 2)).is_ok());
  EXPECT_FALSE(fs::exists(live));
  std::ofstream(fs::path(out) / "manifest.json.tmp-99999-1") << "killed merge";
  ASSERT_TRUE(finalize_batch(out).is_ok());
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST_F(BatchTest, IsolatedInputsThatCrashOrHangFailAloneAndTheRestIsByteIdentical) {
  // a reader that crashes or spins on a damaged file (HDF5 1.10 does on some) must cost
  // that input only; the other inputs come back from their processes bit for bit
  std::ofstream(inputs_[1]) << "crash";
  std::ofstream(inputs_[5]) << "hang";
  const ConvertFn base = converter();
  const ConvertFn convert = [base](const std::string& input, int64_t index) -> Result<std::vector<Episode>> {
    const std::string text = *read_file(input);
    if (text == "crash") {  // as a library's segfault (the default action, even under a sanitizer)
      std::signal(SIGSEGV, SIG_DFL);
      std::raise(SIGSEGV);
    }
    if (text == "hang")
      while (true) std::this_thread::sleep_for(std::chrono::seconds(1));
    return base(input, index);
  };
  BatchOptions o = options();
  o.isolate = true;
  o.input_timeout_s = 2;
  const std::string out = (dir_ / "isolated").string();
  auto r = run_batch(inputs_, out, convert, o);
  ASSERT_TRUE(r.is_ok()) << r.status().to_string();
  ASSERT_EQ(r->failures.size(), 3u);  // the crash, the bad input ep4, the hang
  EXPECT_EQ(r->failures[0].status.to_string(),
            "the converter crashed on this input (signal 11: Segmentation fault), " + inputs_[1]);
  EXPECT_EQ(r->failures[1].status.to_string(),
            "joint 'finger_joint' is NaN, " + inputs_[4] + ", frame 3, field gripper_position");
  EXPECT_EQ(r->failures[2].status.to_string(),
            "the converter did not finish within 2 s on this input (killed), " + inputs_[5]);
  EXPECT_EQ(r->converted, 4);
  ASSERT_TRUE(finalize_batch(out).is_ok());
  // the same inputs converted in this process give the same files (the isolating run's
  // failure records name other reasons, so they are left out of the comparison)
  std::ofstream(inputs_[1]) << "bad";
  std::ofstream(inputs_[5]) << "bad";
  const std::string direct = (dir_ / "direct").string();
  ASSERT_TRUE(run_batch(inputs_, direct, converter(), options()).is_ok());
  ASSERT_TRUE(finalize_batch(direct).is_ok());
  auto without_failures = [](std::map<std::string, std::string> m) {
    for (auto it = m.begin(); it != m.end();)
      it = it->first.find(".failed.json") != std::string::npos ? m.erase(it) : std::next(it);
    return m;
  };
  EXPECT_EQ(without_failures(files(out)), without_failures(files(direct)));
  for (const auto& e : fs::directory_iterator(out))
    EXPECT_EQ(e.path().filename().string().rfind(".gala-isolate", 0), std::string::npos);
}

TEST_F(BatchTest, FinalizeNamesMissingGroups) {
  const std::string out = (dir_ / "out").string();
  ASSERT_TRUE(run_batch(inputs_, out, converter(), options(0, 2)).is_ok());  // groups 0 and 2
  auto m = finalize_batch(out);
  ASSERT_FALSE(m.is_ok());
  EXPECT_NE(m.status().message().find("2 groups not converted yet (groups 1, 3)"), std::string::npos)
      << m.status().to_string();
  EXPECT_TRUE(finalize_batch(out, "shard", /*allow_missing=*/true).is_ok());
}

TEST_F(BatchTest, AnotherBatchInTheSameFolderIsRefused) {
  const std::string out = (dir_ / "out").string();
  ASSERT_TRUE(run_batch(inputs_, out, converter(), options()).is_ok());
  std::vector<std::string> fewer(inputs_.begin(), inputs_.begin() + 3);
  auto r = run_batch(fewer, out, converter(), options());
  ASSERT_FALSE(r.is_ok());
  EXPECT_NE(r.status().message().find("another"), std::string::npos) << r.status().to_string();
}

TEST_F(BatchTest, ExpandInputsFromGlobsAndListFiles) {
  auto g = expand_inputs({(dir_ / "raw" / "ep[0-2].txt").string()});
  ASSERT_TRUE(g.is_ok());
  EXPECT_EQ(g->size(), 3u);
  std::ofstream(dir_ / "list.txt") << "# inputs\nraw/ep6.txt\nraw/ep1.txt\n\n";
  auto l = expand_inputs({"@" + (dir_ / "list.txt").string(), inputs_[1]});
  ASSERT_TRUE(l.is_ok()) << l.status().to_string();
  ASSERT_EQ(l->size(), 2u);  // sorted, duplicates removed
  EXPECT_EQ(fs::path((*l)[0]).filename(), "ep1.txt");
  auto none = expand_inputs({(dir_ / "raw" / "*.h5").string()});
  ASSERT_FALSE(none.is_ok());
  EXPECT_NE(none.status().message().find("matches no input"), std::string::npos);
}

TEST_F(BatchTest, ParsePart) {
  auto p = parse_part("3/8");
  ASSERT_TRUE(p.is_ok());
  EXPECT_EQ(p->first, 3);
  EXPECT_EQ(p->second, 8);
  for (const char* bad : {"8/8", "-1/4", "3", "a/b", "1/0", "1/2x"}) {
    auto b = parse_part(bad);
    ASSERT_FALSE(b.is_ok()) << bad;
    EXPECT_EQ(exit_code(b.status()), 2);
  }
}

}  // namespace
}  // namespace gala::shard
