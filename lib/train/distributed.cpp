// The job's layout from the environment, the c10d rendezvous and the collectives.
#include "train/distributed.h"

#include <torch/csrc/distributed/c10d/FileStore.hpp>
#include <torch/csrc/distributed/c10d/PrefixStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string_view>

#include "train/distributed_impl.h"

namespace gala::train {
namespace {

// a whole-string integer, or nullopt
std::optional<int64_t> to_integer(const char* text) {
  if (text == nullptr || *text == '\0') return std::nullopt;
  const std::string_view s(text);
  int64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return v;
}

}  // namespace

std::string first_host_of_nodelist(const std::string& nodelist) {
  // the first entry is what precedes the first comma outside brackets
  size_t end = 0;
  int depth = 0;
  for (; end < nodelist.size(); ++end) {
    if (nodelist[end] == '[') ++depth;
    if (nodelist[end] == ']') --depth;
    if (nodelist[end] == ',' && depth == 0) break;
  }
  const std::string first = nodelist.substr(0, end);
  const size_t open = first.find('[');
  if (open == std::string::npos) return first;
  // "gpu[003-010,012]": the prefix and the first number of the first range, zeros kept
  const std::string inside = first.substr(open + 1);
  const size_t stop = inside.find_first_of("-,]");
  return first.substr(0, open) + inside.substr(0, stop);
}

Result<DistributedOptions> distributed_from_environment(const std::function<const char*(const char*)>& getenv_fn) {
  const auto env = [&](const char* name) -> const char* {
    const char* v = getenv_fn ? getenv_fn(name) : std::getenv(name);
    return v != nullptr && *v != '\0' ? v : nullptr;
  };
  const auto integer = [&](const char* name) -> Result<int64_t> {
    const auto v = to_integer(env(name));
    if (!v) return invalid_argument(std::string(name) + "='" + env(name) + "' is not an integer",
                                    ErrorContext{.field = name});
    return *v;
  };
  DistributedOptions o;
  if (env("WORLD_SIZE")) {
    o.source = "torchrun";
    GALA_ASSIGN_OR_RETURN(const int64_t world, integer("WORLD_SIZE"));
    if (!env("RANK")) return invalid_argument("WORLD_SIZE is set but RANK is not", ErrorContext{.field = "RANK"});
    GALA_ASSIGN_OR_RETURN(const int64_t rank, integer("RANK"));
    o.world_size = int(world);
    o.rank = int(rank);
    if (env("TORCHELASTIC_USE_AGENT_STORE") && std::string_view(env("TORCHELASTIC_USE_AGENT_STORE")) == "True") {
      o.launcher_store = true;
      o.store_prefix = std::string("gala/") + (env("TORCHELASTIC_RESTART_COUNT") ? env("TORCHELASTIC_RESTART_COUNT") : "0") + "/";
    }
    if (env("LOCAL_RANK")) {
      GALA_ASSIGN_OR_RETURN(const int64_t local, integer("LOCAL_RANK"));
      o.local_rank = int(local);
      o.local_world_size = 0;
    } else {
      o.local_rank = o.rank;
      o.local_world_size = o.world_size;
    }
    if (env("LOCAL_WORLD_SIZE")) {
      GALA_ASSIGN_OR_RETURN(const int64_t local, integer("LOCAL_WORLD_SIZE"));
      o.local_world_size = int(local);
    }
  } else if (env("SLURM_NTASKS")) {
    o.source = "slurm";
    GALA_ASSIGN_OR_RETURN(const int64_t world, integer("SLURM_NTASKS"));
    o.world_size = int(world);
    if (o.world_size > 1) {
      if (!env("SLURM_PROCID"))
        return invalid_argument("SLURM_NTASKS is set but SLURM_PROCID is not (start the ranks with srun)",
                                ErrorContext{.field = "SLURM_PROCID"});
      GALA_ASSIGN_OR_RETURN(const int64_t rank, integer("SLURM_PROCID"));
      o.rank = int(rank);
      if (env("SLURM_LOCALID")) {
        GALA_ASSIGN_OR_RETURN(const int64_t local, integer("SLURM_LOCALID"));
        o.local_rank = int(local);
      }
      o.local_world_size = 0;
      if (env("SLURM_NTASKS_PER_NODE")) {
        GALA_ASSIGN_OR_RETURN(const int64_t local, integer("SLURM_NTASKS_PER_NODE"));
        o.local_world_size = int(local);
      }
      if (!env("MASTER_ADDR") && env("SLURM_JOB_NODELIST")) o.master_addr = first_host_of_nodelist(env("SLURM_JOB_NODELIST"));
      if (!env("MASTER_PORT") && env("SLURM_JOB_ID")) {
        GALA_ASSIGN_OR_RETURN(const int64_t job, integer("SLURM_JOB_ID"));
        o.master_port = int(20000 + job % 20000);
      }
    }
  } else {
    return o;
  }
  if (o.world_size < 1)
    return invalid_argument("a world of " + std::to_string(o.world_size) + " processes",
                            ErrorContext{.field = o.source == "slurm" ? "SLURM_NTASKS" : "WORLD_SIZE"});
  if (o.rank < 0 || o.rank >= o.world_size)
    return invalid_argument("rank " + std::to_string(o.rank) + " is outside a world of " +
                                std::to_string(o.world_size),
                            ErrorContext{.field = o.source == "slurm" ? "SLURM_PROCID" : "RANK"});
  if (o.local_world_size < 0 || o.local_world_size > o.world_size)
    return invalid_argument("a machine's share of " + std::to_string(o.local_world_size) + " processes in a world of " +
                                std::to_string(o.world_size),
                            ErrorContext{.field = o.source == "slurm" ? "SLURM_NTASKS_PER_NODE" : "LOCAL_WORLD_SIZE"});
  if (env("GALA_DIST_TIMEOUT_S")) {
    char* end = nullptr;
    const double t = std::strtod(env("GALA_DIST_TIMEOUT_S"), &end);
    if (end == nullptr || *end != '\0' || !(t > 0))
      return invalid_argument("GALA_DIST_TIMEOUT_S must be a positive number of seconds",
                              ErrorContext{.field = "GALA_DIST_TIMEOUT_S"});
    o.timeout_s = t;
  }
  if (env("MASTER_ADDR")) o.master_addr = env("MASTER_ADDR");
  if (env("MASTER_PORT")) {
    GALA_ASSIGN_OR_RETURN(const int64_t port, integer("MASTER_PORT"));
    if (port <= 0 || port > 65535)
      return invalid_argument("MASTER_PORT must be 1 … 65535", ErrorContext{.field = "MASTER_PORT"});
    o.master_port = int(port);
  }
  if (env("GALA_DIST_FILE")) o.file_store = env("GALA_DIST_FILE");
  if (o.distributed() && o.file_store.empty() && (o.master_addr.empty() || o.master_port == 0))
    return invalid_argument("a " + std::to_string(o.world_size) + "-process job (" + o.source +
                                ") needs MASTER_ADDR and MASTER_PORT, or GALA_DIST_FILE for a file rendezvous",
                            ErrorContext{.field = o.master_addr.empty() ? "MASTER_ADDR" : "MASTER_PORT"});
  return o;
}

Result<std::vector<int>> core_block(std::vector<int> cpus, int local_rank, int local_world) {
  if (local_world < 1 || local_rank < 0 || local_rank >= local_world)
    return invalid_argument("local rank " + std::to_string(local_rank) + " is outside a machine's " +
                            std::to_string(local_world) + " processes");
  std::ranges::sort(cpus);
  const auto [first, last] = std::ranges::unique(cpus);
  cpus.erase(first, last);
  if (int(cpus.size()) < local_world)
    return invalid_argument(std::to_string(local_world) + " processes on this machine share " +
                            std::to_string(cpus.size()) + " CPUs: --bind-cores needs one CPU per process at least");
  const size_t k = cpus.size() / size_t(local_world);
  return std::vector<int>(cpus.begin() + std::ptrdiff_t(k * size_t(local_rank)),
                          cpus.begin() + std::ptrdiff_t(k * size_t(local_rank + 1)));
}

Result<std::vector<int>> bind_to_cores(const DistributedOptions& o) {
  if (o.local_world_size == 0)
    return invalid_argument("--bind-cores needs the number of this job's processes on this machine: set "
                            "LOCAL_WORLD_SIZE (SLURM_NTASKS_PER_NODE under Slurm), or bind with the launcher "
                            "(srun --cpu-bind=cores)",
                            ErrorContext{.field = o.source == "slurm" ? "SLURM_NTASKS_PER_NODE" : "LOCAL_WORLD_SIZE"});
  cpu_set_t now;
  CPU_ZERO(&now);
  if (::sched_getaffinity(0, sizeof now, &now) != 0)
    return io_error(std::string("cannot read this process's CPUs: ") + std::strerror(errno));
  std::vector<int> cpus;
  for (int c = 0; c < CPU_SETSIZE; ++c)
    if (CPU_ISSET(c, &now)) cpus.push_back(c);
  GALA_ASSIGN_OR_RETURN(std::vector<int> mine, core_block(cpus, o.local_rank, o.local_world_size));
  cpu_set_t set;
  CPU_ZERO(&set);
  for (const int c : mine) CPU_SET(c, &set);
  // every thread of the process (a thread's affinity is its own; those started later inherit it)
  std::error_code ec;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task", ec)) {
    const auto tid = to_integer(task.path().filename().c_str());
    if (tid && ::sched_setaffinity(pid_t(*tid), sizeof set, &set) != 0 && errno != ESRCH)
      return io_error(std::string("cannot bind this process to CPUs: ") + std::strerror(errno));
  }
  if (ec) return io_error("cannot list this process's threads to bind them to CPUs: " + ec.message());
  return mine;
}

namespace detail {

struct Communicator::Impl {
  DistributedOptions options;
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
  double seconds = 0;  // in the collectives so far

  // waits for a c10d operation; its failure names the operation
  void wait(const c10::intrusive_ptr<c10d::Work>& work, const char* what) {
    try {
      work->wait();
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string("distributed ") + what + " failed on rank " +
                               std::to_string(options.rank) + ": " + e.what());
    }
  }
};

Communicator::Communicator() : impl_(std::make_unique<Impl>()) {}
Communicator::~Communicator() = default;
int Communicator::rank() const { return impl_->options.rank; }
int Communicator::world_size() const { return impl_->options.world_size; }
double Communicator::seconds() const { return impl_->seconds; }

namespace {
// adds the wall time of its scope to `total`
class Timed {
 public:
  explicit Timed(double& total) : total_(total), t0_(std::chrono::steady_clock::now()) {}
  ~Timed() { total_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count(); }
  Timed(const Timed&) = delete;
  Timed& operator=(const Timed&) = delete;

 private:
  double& total_;
  std::chrono::steady_clock::time_point t0_;
};
}  // namespace

Result<std::unique_ptr<Communicator>> Communicator::connect(const DistributedOptions& o) {
  std::unique_ptr<Communicator> c(new Communicator());
  Impl& m = *c->impl_;
  m.options = o;
  const auto timeout = std::chrono::milliseconds(int64_t(o.timeout_s * 1000));
  const std::string where = o.file_store.empty() ? o.master_addr + ":" + std::to_string(o.master_port) : o.file_store;
  try {
    if (!o.file_store.empty()) {
      m.store = c10::make_intrusive<c10d::FileStore>(o.file_store, o.world_size);
      m.store->setTimeout(timeout);
    } else {
      c10d::TCPStoreOptions so;
      so.port = uint16_t(o.master_port);
      so.isServer = o.rank == 0 && !o.launcher_store;
      so.numWorkers = size_t(o.world_size);
      so.waitWorkers = true;
      so.timeout = timeout;
      m.store = c10::make_intrusive<c10d::TCPStore>(o.master_addr, so);
      // a store the launcher serves holds its own keys, and those of earlier restarts
      if (!o.store_prefix.empty()) m.store = c10::make_intrusive<c10d::PrefixStore>(o.store_prefix, m.store);
    }
    auto options = c10d::ProcessGroupGloo::Options::create(timeout);
    // GLOO_SOCKET_IFNAME picks the interface as for PyTorch; else the hostname's address
    // (c10d falls back to the loopback interface when it does not resolve)
    if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname != nullptr && *ifname != '\0')
      options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    else
      options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    m.group = c10::make_intrusive<c10d::ProcessGroupGloo>(m.store, o.rank, o.world_size, options);
  } catch (const std::exception& e) {
    return io_error("cannot join the " + std::to_string(o.world_size) + "-process job as rank " +
                        std::to_string(o.rank) + " through " + where + ": " + e.what(),
                    ErrorContext{.path = o.file_store});
  }
  return c;
}

void Communicator::sum(const std::vector<torch::Tensor>& tensors) {
  if (tensors.empty()) return;
  const Timed timed(impl_->seconds);
  std::vector<torch::Tensor> flat_parts;
  for (const auto& t : tensors) flat_parts.push_back(t.reshape({-1}));
  std::vector<torch::Tensor> buffer{torch::cat(flat_parts)};
  impl_->wait(impl_->group->allreduce(buffer), "sum");
  int64_t offset = 0;
  for (const auto& t : tensors) {
    const int64_t n = t.numel();
    t.copy_(buffer[0].narrow(0, offset, n).view(t.sizes()));
    offset += n;
  }
}

std::vector<torch::Tensor> Communicator::gather(const torch::Tensor& t) {
  const Timed timed(impl_->seconds);
  std::vector<torch::Tensor> input{t.contiguous()};
  std::vector<std::vector<torch::Tensor>> output(1);
  for (int r = 0; r < world_size(); ++r) output[0].push_back(torch::empty_like(input[0]));
  impl_->wait(impl_->group->allgather(output, input), "gather");
  return output[0];
}

void Communicator::barrier() {
  const Timed timed(impl_->seconds);
  impl_->wait(impl_->group->barrier(), "barrier");
}

}  // namespace detail
}  // namespace gala::train
