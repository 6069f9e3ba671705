// Data-parallel training over processes and machines (docs/distributed.md): who this
// process is in the job, read from the environment that torchrun and Slurm set, and the
// rendezvous that joins the processes. Torch-free; the collectives live in distributed.cpp.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/status.h"

namespace gala::train {

/// One process's place in a data-parallel job. world_size 1 is the ordinary single-process run.
struct DistributedOptions {
  int rank = 0;        ///< 0 … world_size − 1; rank 0 writes the log and the checkpoints
  int world_size = 1;  ///< processes in the job
  int local_rank = 0;  ///< rank among the processes of this machine (picks the CUDA device)
  /// processes of the job on this machine (0: not known, as under Slurm without
  /// SLURM_NTASKS_PER_NODE)
  int local_world_size = 1;
  /// Rendezvous through a TCP store that rank 0 serves at master_addr:master_port ...
  std::string master_addr;
  int master_port = 0;
  /// ... or, when set, through a file on a folder every process sees (no network port;
  /// the file must not exist or be empty when the job starts)
  std::string file_store;
  /// The launcher already serves the TCP store at master_addr:master_port (torchrun's
  /// agent: TORCHELASTIC_USE_AGENT_STORE=True), so rank 0 connects to it like the others;
  /// keys then carry the prefix "gala/<TORCHELASTIC_RESTART_COUNT>/".
  bool launcher_store = false;
  std::string store_prefix;
  double timeout_s = 1800;  ///< a collective or the rendezvous that waits longer fails
  /// Where the values came from ("torchrun", "slurm", "options"), for messages.
  std::string source = "options";

  bool distributed() const { return world_size > 1; }
};

/// Reads the job's layout from environment variables (`getenv` is std::getenv unless a
/// test passes its own):
/// - torchrun / torch.distributed style: WORLD_SIZE, RANK, LOCAL_RANK, LOCAL_WORLD_SIZE,
///   MASTER_ADDR, MASTER_PORT (and TORCHELASTIC_USE_AGENT_STORE, TORCHELASTIC_RESTART_COUNT
///   from `torchrun --no-python`); without LOCAL_RANK every rank is on this machine;
/// - otherwise Slurm (`srun`, one task per process): SLURM_NTASKS, SLURM_PROCID,
///   SLURM_LOCALID, SLURM_NTASKS_PER_NODE; MASTER_ADDR defaults to the first host of SLURM_JOB_NODELIST and
///   MASTER_PORT to 20000 + SLURM_JOB_ID mod 20000 (so two jobs on one node differ);
/// - GALA_DIST_FILE, when set, rendezvous through that file instead of TCP;
///   GALA_DIST_TIMEOUT_S overrides the timeout.
/// Without WORLD_SIZE or SLURM_NTASKS (or with a world of 1) the result is the
/// single-process default. Errors: invalid_argument naming the variable (not a number, a
/// rank outside the world, no MASTER_ADDR/MASTER_PORT and no file store).
Result<DistributedOptions> distributed_from_environment(
    const std::function<const char*(const char*)>& getenv = {});

/// The first host of a Slurm node list: "gpu[003-010,012],cpu1" → "gpu003".
std::string first_host_of_nodelist(const std::string& nodelist);

/// The CPUs that local rank `local_rank` of `local_world` takes when `cpus` (the CPU
/// numbers a process may run on) are shared out in equal blocks of consecutive entries, in
/// ascending order; the n mod local_world left over stay unused. Errors: invalid_argument
/// when there are fewer CPUs than ranks, or the local rank is outside the local world.
Result<std::vector<int>> core_block(std::vector<int> cpus, int local_rank, int local_world);

/// `gala-train --bind-cores`: binds every thread of this process to its core_block of the
/// CPUs it may run on now (sched_getaffinity), so that the ranks of one machine do not
/// share cores; returns those CPUs. Errors: invalid_argument when the machine's process
/// count is not known (o.local_world_size 0), or from core_block; io_error when the
/// kernel refuses the affinity.
Result<std::vector<int>> bind_to_cores(const DistributedOptions& o);

}  // namespace gala::train
