// The layout of a data-parallel job as torchrun and Slurm describe it in the environment
// (train/distributed.h); the training itself is tested in trainer_test.cpp.
#include "train/distributed.h"

#include <gtest/gtest.h>
#include <sched.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace gala::train {
namespace {

using Env = std::map<std::string, std::string>;

Result<DistributedOptions> from(const Env& env) {
  return distributed_from_environment([&](const char* name) -> const char* {
    const auto it = env.find(name);
    return it == env.end() ? nullptr : it->second.c_str();
  });
}

TEST(DistributedEnvTest, NoJobIsOneProcess) {
  const auto o = value_or_throw(from({}));
  EXPECT_EQ(o.world_size, 1);
  EXPECT_EQ(o.rank, 0);
  EXPECT_FALSE(o.distributed());
  // a Slurm allocation of one task is not a job of several either
  EXPECT_FALSE(value_or_throw(from({{"SLURM_NTASKS", "1"}, {"SLURM_PROCID", "0"}})).distributed());
}

TEST(DistributedEnvTest, TorchrunVariables) {
  const auto o = value_or_throw(from({{"WORLD_SIZE", "8"}, {"RANK", "5"}, {"LOCAL_RANK", "1"},
                                      {"MASTER_ADDR", "node07"}, {"MASTER_PORT", "29500"}}));
  EXPECT_EQ(o.world_size, 8);
  EXPECT_EQ(o.rank, 5);
  EXPECT_EQ(o.local_rank, 1);
  EXPECT_EQ(o.master_addr, "node07");
  EXPECT_EQ(o.master_port, 29500);
  EXPECT_EQ(o.source, "torchrun");
  EXPECT_TRUE(o.file_store.empty());
  // torchrun's variables win over Slurm's (torchrun started inside an allocation)
  const auto t = value_or_throw(from({{"WORLD_SIZE", "2"}, {"RANK", "1"}, {"MASTER_ADDR", "a"}, {"MASTER_PORT", "1"},
                                      {"SLURM_NTASKS", "4"}, {"SLURM_PROCID", "3"}}));
  EXPECT_EQ(t.world_size, 2);
  EXPECT_EQ(t.rank, 1);
  EXPECT_EQ(t.local_rank, 1);  // LOCAL_RANK missing: the rank
}

// torchrun >= 2 serves the store itself (its agent's): every rank is a client of it,
// under a prefix per restart
TEST(DistributedEnvTest, TorchrunAgentStore) {
  const auto o = value_or_throw(from({{"WORLD_SIZE", "2"}, {"RANK", "0"}, {"MASTER_ADDR", "127.0.0.1"},
                                      {"MASTER_PORT", "29500"}, {"TORCHELASTIC_USE_AGENT_STORE", "True"},
                                      {"TORCHELASTIC_RESTART_COUNT", "3"}}));
  EXPECT_TRUE(o.launcher_store);
  EXPECT_EQ(o.store_prefix, "gala/3/");
  EXPECT_FALSE(value_or_throw(from({{"WORLD_SIZE", "2"}, {"RANK", "0"}, {"MASTER_ADDR", "h"}, {"MASTER_PORT", "1"},
                                    {"TORCHELASTIC_USE_AGENT_STORE", "False"}}))
                   .launcher_store);
}

TEST(DistributedEnvTest, SlurmVariables) {
  const auto o = value_or_throw(from({{"SLURM_NTASKS", "16"}, {"SLURM_PROCID", "9"}, {"SLURM_LOCALID", "1"},
                                      {"SLURM_JOB_NODELIST", "gpu[003-010,012],cpu1"}, {"SLURM_JOB_ID", "123456"}}));
  EXPECT_EQ(o.world_size, 16);
  EXPECT_EQ(o.rank, 9);
  EXPECT_EQ(o.local_rank, 1);
  EXPECT_EQ(o.master_addr, "gpu003");
  EXPECT_EQ(o.master_port, 20000 + 123456 % 20000);
  EXPECT_EQ(o.source, "slurm");
  // what the user exports wins over what gala derives
  const auto m = value_or_throw(from({{"SLURM_NTASKS", "2"}, {"SLURM_PROCID", "0"}, {"SLURM_JOB_NODELIST", "n1"},
                                      {"SLURM_JOB_ID", "7"}, {"MASTER_ADDR", "10.0.0.2"}, {"MASTER_PORT", "4000"}}));
  EXPECT_EQ(m.master_addr, "10.0.0.2");
  EXPECT_EQ(m.master_port, 4000);
}

TEST(DistributedEnvTest, FileRendezvousNeedsNoAddress) {
  const auto o = value_or_throw(from({{"WORLD_SIZE", "2"}, {"RANK", "0"}, {"GALA_DIST_FILE", "/shared/run/store"},
                                      {"GALA_DIST_TIMEOUT_S", "90"}}));
  EXPECT_EQ(o.file_store, "/shared/run/store");
  EXPECT_DOUBLE_EQ(o.timeout_s, 90);
}

TEST(DistributedEnvTest, BadValuesNameTheVariable) {
  const auto field = [](const Env& env) {
    const auto r = from(env);
    EXPECT_FALSE(r.is_ok());
    return r.is_ok() ? std::string() : r.status().where().field;
  };
  EXPECT_EQ(field({{"WORLD_SIZE", "two"}, {"RANK", "0"}}), "WORLD_SIZE");
  EXPECT_EQ(field({{"WORLD_SIZE", "2"}}), "RANK");
  EXPECT_EQ(field({{"WORLD_SIZE", "2"}, {"RANK", "2"}, {"GALA_DIST_FILE", "f"}}), "RANK");
  EXPECT_EQ(field({{"WORLD_SIZE", "2"}, {"RANK", "-1"}, {"GALA_DIST_FILE", "f"}}), "RANK");
  EXPECT_EQ(field({{"WORLD_SIZE", "2"}, {"RANK", "1"}}), "MASTER_ADDR");
  EXPECT_EQ(field({{"WORLD_SIZE", "2"}, {"RANK", "1"}, {"MASTER_ADDR", "h"}}), "MASTER_PORT");
  EXPECT_EQ(field({{"WORLD_SIZE", "2"}, {"RANK", "1"}, {"MASTER_ADDR", "h"}, {"MASTER_PORT", "70000"}}),
            "MASTER_PORT");
  EXPECT_EQ(field({{"SLURM_NTASKS", "4"}}), "SLURM_PROCID");
  EXPECT_EQ(field({{"WORLD_SIZE", "2"}, {"RANK", "0"}, {"GALA_DIST_FILE", "f"}, {"GALA_DIST_TIMEOUT_S", "-3"}}),
            "GALA_DIST_TIMEOUT_S");
  // the messages docs/errors.md lists
  const auto message = [](const Env& env) { return from(env).status().message(); };
  EXPECT_EQ(message({{"WORLD_SIZE", "two"}, {"RANK", "0"}}), "WORLD_SIZE='two' is not an integer");
  EXPECT_EQ(message({{"WORLD_SIZE", "2"}}), "WORLD_SIZE is set but RANK is not");
  EXPECT_EQ(message({{"WORLD_SIZE", "2"}, {"RANK", "2"}, {"GALA_DIST_FILE", "f"}}), "rank 2 is outside a world of 2");
  EXPECT_EQ(message({{"WORLD_SIZE", "2"}, {"RANK", "1"}}),
            "a 2-process job (torchrun) needs MASTER_ADDR and MASTER_PORT, or GALA_DIST_FILE for a file rendezvous");
}

TEST(DistributedEnvTest, FirstHostOfNodelist) {
  EXPECT_EQ(first_host_of_nodelist("node17"), "node17");
  EXPECT_EQ(first_host_of_nodelist("a1,a2"), "a1");
  EXPECT_EQ(first_host_of_nodelist("gpu[003-010,012]"), "gpu003");
  EXPECT_EQ(first_host_of_nodelist("gpu[7,9],x[1-2]"), "gpu7");
  EXPECT_EQ(first_host_of_nodelist("rack2-n[10-11]"), "rack2-n10");
}

TEST(DistributedEnvTest, ProcessesOnThisMachine) {
  // torchrun: LOCAL_WORLD_SIZE; a job started by hand without LOCAL_RANK is all here
  EXPECT_EQ(value_or_throw(from({{"WORLD_SIZE", "8"}, {"RANK", "5"}, {"LOCAL_RANK", "1"}, {"LOCAL_WORLD_SIZE", "4"},
                                 {"GALA_DIST_FILE", "/s"}}))
                .local_world_size,
            4);
  EXPECT_EQ(value_or_throw(from({{"WORLD_SIZE", "2"}, {"RANK", "1"}, {"GALA_DIST_FILE", "/s"}})).local_world_size, 2);
  EXPECT_EQ(value_or_throw(from({{"WORLD_SIZE", "8"}, {"RANK", "5"}, {"LOCAL_RANK", "1"}, {"GALA_DIST_FILE", "/s"}}))
                .local_world_size,
            0);  // not known
  EXPECT_EQ(value_or_throw(from({{"SLURM_NTASKS", "8"}, {"SLURM_PROCID", "5"}, {"SLURM_LOCALID", "1"},
                                 {"SLURM_NTASKS_PER_NODE", "4"}, {"GALA_DIST_FILE", "/s"}}))
                .local_world_size,
            4);
  EXPECT_EQ(value_or_throw(from({})).local_world_size, 1);
  const auto bad = from({{"WORLD_SIZE", "2"}, {"RANK", "1"}, {"LOCAL_WORLD_SIZE", "3"}, {"GALA_DIST_FILE", "/s"}});
  ASSERT_FALSE(bad.is_ok());
  EXPECT_EQ(bad.status().where().field, "LOCAL_WORLD_SIZE");
  EXPECT_NE(bad.status().message().find("a machine's share of 3 processes in a world of 2"), std::string::npos)
      << bad.status().message();
}

TEST(BindCoresTest, EqualBlocksOfConsecutiveCpus) {
  // 6 CPUs (unsorted, as a cpuset may list them) for 2 ranks: 3 each, in order
  EXPECT_EQ(value_or_throw(core_block({5, 0, 1, 9, 3, 4}, 0, 2)), (std::vector<int>{0, 1, 3}));
  EXPECT_EQ(value_or_throw(core_block({5, 0, 1, 9, 3, 4}, 1, 2)), (std::vector<int>{4, 5, 9}));
  // 7 CPUs for 3 ranks: 2 each, the last CPU unused
  EXPECT_EQ(value_or_throw(core_block({0, 1, 2, 3, 4, 5, 6}, 2, 3)), (std::vector<int>{4, 5}));
  EXPECT_EQ(value_or_throw(core_block({2, 3}, 0, 1)), (std::vector<int>{2, 3}));
  const auto few = core_block({0, 1}, 2, 3);
  ASSERT_FALSE(few.is_ok());
  EXPECT_NE(few.status().message().find(
                "3 processes on this machine share 2 CPUs: --bind-cores needs one CPU per process at least"),
            std::string::npos)
      << few.status().message();
  EXPECT_FALSE(core_block({0, 1}, 2, 2).is_ok());
}

std::vector<int> my_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  EXPECT_EQ(::sched_getaffinity(0, sizeof set, &set), 0);
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &set)) cpus.push_back(c);
  return cpus;
}

void set_all_threads(const std::vector<int>& cpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (const int c : cpus) CPU_SET(c, &set);
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task"))
    ::sched_setaffinity(pid_t(std::stoi(task.path().filename().string())), sizeof set, &set);
}

TEST(BindCoresTest, BindsThisProcessToItsBlock) {
  const std::vector<int> before = my_cpus();
  if (before.size() < 2) GTEST_SKIP() << "this process may run on " << before.size() << " CPU only";
  DistributedOptions o;
  o.world_size = 2, o.rank = 1, o.local_rank = 1, o.local_world_size = 2;
  const auto bound = bind_to_cores(o);
  const std::vector<int> after = my_cpus();
  set_all_threads(before);  // the rest of the suite runs as before
  ASSERT_TRUE(bound.is_ok()) << bound.status().to_string();
  EXPECT_EQ(*bound, value_or_throw(core_block(before, 1, 2)));
  EXPECT_EQ(after, *bound);
  EXPECT_EQ(my_cpus(), before);
  // the process count of the machine unknown: no guess
  o.local_world_size = 0;
  const auto unknown = bind_to_cores(o);
  ASSERT_FALSE(unknown.is_ok());
  EXPECT_EQ(unknown.status().where().field, "LOCAL_WORLD_SIZE");
  EXPECT_NE(unknown.status().message().find("--bind-cores needs the number of this job's processes on this machine"),
            std::string::npos)
      << unknown.status().message();
  EXPECT_EQ(my_cpus(), before);
}

}  // namespace
}  // namespace gala::train
