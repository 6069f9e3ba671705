// Training loop, checkpoints and inference of the reference latent-action model.
#include "train/trainer.h"

#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>

#include <fmt/format.h>

#include "core/file.h"
#include "core/hash.h"
#include "core/log.h"
#include "core/rng.h"
#include "pairs/loader.h"
#include "pairs/pair_file.h"
#include "shard/reader.h"
#include "train/distributed_impl.h"
#include "train/model_impl.h"

namespace gala::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr const char* kCheckpointFormat = "gala-lam-checkpoint";

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// `local_rank`: a data-parallel rank's place on its machine picks its GPU
Result<torch::Device> pick_device(const std::string& name, int local_rank = 0) {
  if (name == "cpu") return torch::Device(torch::kCPU);
  if (torch::cuda::is_available()) {
    // cuBLAS needs a fixed workspace for deterministic matrix products; it must be set
    // before the first CUDA call (a value the user exported wins)
    ::setenv("CUBLAS_WORKSPACE_CONFIG", ":4096:8", /*overwrite=*/0);
    const int64_t gpus = int64_t(torch::cuda::device_count());
    return torch::Device(torch::kCUDA, c10::DeviceIndex(gpus > 0 ? local_rank % gpus : 0));
  }
  if (name == "auto") return torch::Device(torch::kCPU);
  return unsupported("device cuda requested but this libtorch has no CUDA device", ErrorContext{.field = "/device"});
}

void set_determinism(const TrainConfig& c, const torch::Device& device) {
  torch::set_num_threads(c.threads);
  // torch parallelises around its BLAS calls; an OpenBLAS pool of its own on top only
  // spins (sched_yield) against torch's threads, so it gets one thread
  using SetThreads = void (*)(int);
  if (auto f = reinterpret_cast<SetThreads>(::dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(1);
  // denormal gradients (tiny offsets of a converging decoder) slow float math tenfold
  at::globalContext().setFlushDenormal(true);
  // on the CPU every op the model uses has a deterministic kernel (runs repeat bit for
  // bit); on CUDA some backward kernels (scatter-based reductions) have none, so there
  // torch only warns about them and runs are close but not bit-identical
  at::globalContext().setDeterministicAlgorithms(true, /*warn_only=*/device.is_cuda());
  torch::manual_seed(rng_key(c.seed, "model", -1, -1, Purpose::kModelInit));
}

// a batch as the model's inputs on `device` (images only when the model has the branch)
detail::LamInputs to_tensors(const pairs::PairBatch& b, const torch::Device& device, bool images) {
  detail::LamInputs t;
  const int64_t B = b.size, N = b.num_points;
  t.start = torch::from_blob(const_cast<float*>(b.start.data()), {B, 2, N, 3}).clone().to(device);
  t.goal = torch::from_blob(const_cast<float*>(b.goal.data()), {B, 2, N, 3}).clone().to(device);
  std::vector<float> valid(size_t(B) * 2), image_valid(static_cast<size_t>(B));
  std::vector<int64_t> lang(static_cast<size_t>(B));
  for (int64_t i = 0; i < B; ++i) {
    valid[size_t(i) * 2] = b.info[size_t(i)].valid[0];
    valid[size_t(i) * 2 + 1] = b.info[size_t(i)].valid[1];
    image_valid[size_t(i)] = b.info[size_t(i)].image_valid;
    lang[size_t(i)] = int64_t(b.info[size_t(i)].language_hash & 0x7fffffffffffffffull);
  }
  t.valid = torch::from_blob(valid.data(), {B, 2}).clone().to(device);
  t.language = torch::from_blob(lang.data(), {B}, torch::kLong).clone().to(device);
  if (images) {
    const int64_t S = b.image_size;
    // [pair][row][column][RGB] bytes → (B, 3, S, S) floats in [0, 1]
    const auto to_float = [&](const std::vector<uint8_t>& px) {
      return torch::from_blob(const_cast<uint8_t*>(px.data()), {B, S, S, 3}, torch::kUInt8)
          .permute({0, 3, 1, 2})
          .to(torch::kFloat)
          .div(255.0)
          .contiguous()
          .to(device);
    };
    t.start_image = to_float(b.start_image);
    t.goal_image = to_float(b.goal_image);
    t.image_valid = torch::from_blob(image_valid.data(), {B}).clone().to(device);
  }
  return t;
}

// exp(entropy) and distinct count of a code histogram
struct CodeUsage {
  double perplexity = 0;
  int used = 0;
};
// `hist`: assignments per code (the batch's, summed over ranks in a data-parallel run)
CodeUsage code_usage(const torch::Tensor& hist) {
  const auto p = hist.to(torch::kCPU).to(torch::kDouble) / hist.sum().item<double>();
  const auto nz = p.masked_select(p > 0);
  return {std::exp(-(nz * nz.log()).sum().item<double>()), int(nz.numel())};
}

Status save_archive(torch::serialize::OutputArchive& archive, const std::string& path) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  try {
    archive.save_to(tmp);
  } catch (const std::exception& e) {
    return io_error(std::string("cannot write checkpoint: ") + e.what(), ErrorContext{.path = path});
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return io_error("cannot rename checkpoint into place: " + ec.message(), ErrorContext{.path = path});
  return Status::ok();
}

Result<json> read_meta(torch::serialize::InputArchive& archive, const std::string& path) {
  c10::IValue meta;
  if (!archive.try_read("meta", meta) || !meta.isString())
    return data_loss("not a gala checkpoint (no meta record)", ErrorContext{.path = path, .field = "meta"});
  auto j = json::parse(meta.toStringRef(), nullptr, false);
  if (j.is_discarded() || j.value("format", "") != kCheckpointFormat)
    return data_loss("not a gala checkpoint (bad meta record)", ErrorContext{.path = path, .field = "meta"});
  return j;
}

Result<torch::serialize::InputArchive> open_archive(const std::string& path) {
  if (!fs::exists(path)) return not_found("checkpoint does not exist", ErrorContext{.path = path});
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const std::exception& e) {
    return data_loss("not a readable checkpoint", ErrorContext{.path = path});
  }
  return archive;
}

}  // namespace

json StepStats::to_json() const {
  json j = {{"step", step}, {"loss", loss}, {"lr", learning_rate}, {"grad_norm", grad_norm}};
  if (point_clouds) {
    j.update({{"rec_forward", rec_forward},
              {"rec_backward", rec_backward},
              {"commitment", commitment},
              {"perplexity", perplexity},
              {"codebook_usage", usage},
              {"codes_used", codes_used},
              {"dead_code_restarts", dead_restarts}});
  }
  if (visual) {
    j.update({{"image_rec_forward", image_rec_forward},
              {"image_rec_backward", image_rec_backward},
              {"visual_commitment", visual_commitment},
              {"visual_codebook_loss", visual_codebook_loss},
              {"visual_perplexity", visual_perplexity},
              {"visual_codebook_usage", visual_usage},
              {"visual_codes_used", visual_codes_used},
              {"visual_dead_code_restarts", visual_dead_restarts}});
  }
  if (!embodiments.empty()) j["embodiments"] = embodiments;
  if (!datasets.empty()) j["datasets"] = datasets;
  j.update({{"dead_code_restarts_total", total_restarts},
            {"step_s", step_s},
            {"pairs_per_s", step_s > 0 ? batch_size / step_s : 0.0},
            {"data_wait_share", step_s > 0 ? data_wait_s / step_s : 0.0},
            {"comm_share", step_s > 0 ? comm_s / step_s : 0.0}});
  return j;
}

struct Trainer::Impl {
  TrainConfig config;
  std::string manifest_hash;
  torch::Device device{torch::kCPU};
  std::optional<pairs::PairSampler> sampler;
  std::unique_ptr<pairs::PairLoader> loader;
  std::optional<pairs::PairSet> fixed;
  int num_points = 0;
  detail::Lam model{nullptr};
  std::unique_ptr<torch::optim::Adam> optimizer;
  int64_t step = 0;
  int64_t total_restarts = 0;
  // data-parallel: this process's rank among `world` (1: a single-process run, no comm)
  std::unique_ptr<detail::Communicator> comm;
  int rank = 0;
  int world = 1;

  bool writes() const { return rank == 0; }
  // pairs of one step on this rank: rank r takes pairs [r·B/W, (r+1)·B/W) of the step's B,
  // so the step's pairs are those of a one-process run whatever W is
  int local_batch() const { return config.train.batch_size / world; }

  void start_loader() {
    if (!sampler) return;
    loader.reset();
    // loader batch b holds global pairs [b·B/W, (b+1)·B/W): step s on rank r is b = s·W + r
    loader = std::make_unique<pairs::PairLoader>(*sampler, pairs::LoaderOptions{.batch_size = local_batch(),
                                                                                .first_batch = step * world + rank,
                                                                                .batch_stride = world,
                                                                                .threads = config.data.loader_threads,
                                                                                .capacity = config.data.prefetch});
  }

  // across ranks: this rank's rows of the step (each rank's forward rows, then its
  // backward ones) → the whole step's in one process's order (merge_rows)
  torch::Tensor rows_of_all_ranks(const torch::Tensor& local, int64_t directions) {
    return comm ? detail::merge_rows(comm->gather(local), directions) : local;
  }
  // assignments per code of this rank's codes of the step (the step's collective sums them)
  static torch::Tensor code_histogram(const std::vector<torch::Tensor>& codes, int codebook_size) {
    return torch::bincount(torch::cat(codes).reshape({-1}).to(torch::kCPU), {}, codebook_size).to(torch::kFloat);
  }

  // the batch of step `step`, and how long we waited for it
  Result<pairs::PairBatch> next_batch(double* wait_s) {
    if (loader) {
      const double before = loader->wait_seconds();
      auto r = loader->next();
      *wait_s = loader->wait_seconds() - before;
      return r;
    }
    const auto t0 = Clock::now();
    const pairs::PairBatch& all = fixed->pairs;
    pairs::PairBatch b;
    const int B = local_batch();
    // images only for a visual model (a version-2 pair file; create() checked the size)
    const int image_size = config.model.visual.enabled ? all.image_size : 0;
    b.resize(B, all.num_points, image_size);
    for (int i = 0; i < B; ++i) {
      const int src = int((step * config.train.batch_size + rank * B + i) % all.size);
      std::ranges::copy(all.start_pair(src), b.start_pair(i).begin());
      std::ranges::copy(all.goal_pair(src), b.goal_pair(i).begin());
      if (image_size > 0) {
        std::memcpy(b.start_image_at(i), all.start_image_at(src), b.image_bytes());
        std::memcpy(b.goal_image_at(i), all.goal_image_at(src), b.image_bytes());
      }
      b.info[size_t(i)] = all.info[size_t(src)];
    }
    *wait_s = seconds_since(t0);
    return b;
  }

  int image_size() const { return config.model.visual.enabled ? config.data.sampler.image_size : 0; }

  // every rank must train the same model on the same data: the configuration (as
  // validated, command-line overrides included, less the paths a rank may see under
  // another name), the manifest and the initial weights agree
  Status check_ranks_agree() {
    json same = config.source;
    same.erase("output");
    if (same.contains("data")) {
      same["data"].erase("dataset"), same["data"].erase("fixed_pairs");
      if (same["data"].contains("datasets"))
        for (auto& entry : same["data"]["datasets"]) entry.erase("path");
    }
    double weights = 0;
    for (const auto& p : model->parameters()) weights += p.detach().to(torch::kDouble).abs().sum().item<double>();
    // XXH64 digests as two exact 32-bit halves each, and the weights' L1 norm, in doubles
    const uint64_t c = xxh64(same.dump()), d = xxh64(manifest_hash);
    const auto mine = torch::tensor(
        {double(c >> 32), double(c & 0xffffffffu), double(d >> 32), double(d & 0xffffffffu), weights}, torch::kDouble);
    const auto all = comm->gather(mine);
    const char* what[] = {"configuration", "configuration", "dataset manifest", "dataset manifest", "initial weights"};
    const char* field[] = {"/", "/", "/data/dataset", "/data/dataset", "/model"};
    for (int r = 1; r < world; ++r) {
      for (int k = 0; k < int(mine.numel()); ++k) {
        if (all[size_t(r)][k].item<double>() != all[0][k].item<double>())
          return invalid_argument(fmt::format("rank {} has another {} than rank 0 (every rank needs the same "
                                              "configuration, dataset and gala build)",
                                              r, what[k]),
                                  ErrorContext{.field = field[k]});
      }
    }
    return Status::ok();
  }

  // the batch's pairs per embodiment and, with data.datasets, per entry (sampled pairs
  // only: a pair file's records name no embodiment)
  void count_pairs(const pairs::PairBatch& batch, StepStats* st) {
    if (!sampler) return;
    for (const pairs::PairInfo& info : batch.info) {
      ++st->embodiments[sampler->embodiment(info.spec.episode)];
      if (!config.data.datasets.empty()) ++st->datasets[config.data.datasets[size_t(info.spec.dataset)].name];
    }
  }
  // data-parallel: this rank's counts in a fixed key order (every embodiment of the data,
  // then every entry), for the step's collective to sum; empty without sampled pairs
  torch::Tensor pair_counts(const StepStats& st) const {
    if (!sampler) return torch::zeros({0}, torch::kFloat);
    const size_t E = embodiment_names.size(), D = config.data.datasets.size();
    auto counts = torch::zeros({int64_t(E + D)}, torch::kFloat);
    auto* c = counts.data_ptr<float>();
    for (size_t k = 0; k < E; ++k) {
      const auto it = st.embodiments.find(embodiment_names[k]);
      c[k] = it == st.embodiments.end() ? 0.0f : float(it->second);
    }
    for (size_t k = 0; k < D; ++k) {
      const auto it = st.datasets.find(config.data.datasets[k].name);
      c[E + k] = it == st.datasets.end() ? 0.0f : float(it->second);
    }
    return counts;
  }
  // the whole step's counts (summed over the ranks) back into `st`, zero counts left out
  // as in count_pairs
  void set_pair_counts(const torch::Tensor& summed, StepStats* st) const {
    if (!sampler) return;
    const size_t E = embodiment_names.size(), D = config.data.datasets.size();
    const torch::Tensor counts = summed.to(torch::kCPU).contiguous();
    const float* c = counts.data_ptr<float>();
    st->embodiments.clear();
    st->datasets.clear();
    for (size_t k = 0; k < E; ++k)
      if (c[k] > 0) st->embodiments[embodiment_names[k]] = int(c[k]);
    for (size_t k = 0; k < D; ++k)
      if (c[E + k] > 0) st->datasets[config.data.datasets[k].name] = int(c[E + k]);
  }
  std::vector<std::string> embodiment_names;  // of every episode, sorted (data-parallel counts; set in create)

  json meta() const {
    return {{"format", kCheckpointFormat},
            {"version", 1},
            {"step", step},
            {"num_points", num_points},
            {"image_size", image_size()},
            {"config", config.source},
            {"manifest_hash", manifest_hash},
            {"total_restarts", total_restarts}};
  }
};

Trainer::Trainer() : impl_(std::make_unique<Impl>()) {}
Trainer::~Trainer() = default;
int64_t Trainer::steps_done() const { return impl_->step; }
const TrainConfig& Trainer::config() const { return impl_->config; }
int64_t Trainer::num_parameters() const {
  int64_t n = 0;
  for (const auto& p : impl_->model->parameters()) n += p.numel();
  return n;
}

std::vector<std::pair<std::string, std::vector<float>>> Trainer::model_state() const {
  std::vector<std::pair<std::string, std::vector<float>>> out;
  const auto add = [&](const std::string& name, const torch::Tensor& t) {
    const auto c = t.detach().to(torch::kCPU).to(torch::kFloat).contiguous();
    out.emplace_back(name, std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel()));
  };
  for (const auto& p : impl_->model->named_parameters()) add(p.key(), p.value());
  for (const auto& b : impl_->model->named_buffers()) add(b.key(), b.value());
  return out;
}

Result<std::unique_ptr<Trainer>> Trainer::create(const TrainConfig& config, const DistributedOptions& distributed) {
  std::unique_ptr<Trainer> t(new Trainer());
  Impl& m = *t->impl_;
  m.config = config;
  m.rank = distributed.rank;
  m.world = distributed.world_size;
  if (m.world > 1 && config.train.batch_size % (m.world * config.train.grad_accumulation) != 0)
    return invalid_argument(fmt::format("train.batch_size {} is not divisible by {} processes × train.grad_accumulation "
                                        "{} (every rank takes an equal share of each step's pairs)",
                                        config.train.batch_size, m.world, config.train.grad_accumulation),
                            ErrorContext{.field = "/train/batch_size"});
  GALA_ASSIGN_OR_RETURN(m.device, pick_device(config.device, distributed.local_rank));
  if (!config.data.fixed_pairs.empty()) {
    GALA_ASSIGN_OR_RETURN(auto set, pairs::read_pair_file(config.data.fixed_pairs));
    if (set.pairs.size == 0)
      return invalid_argument("pair file holds no pairs", ErrorContext{.path = config.data.fixed_pairs});
    if (config.model.visual.enabled && set.pairs.image_size != config.data.sampler.image_size) {
      return invalid_argument(set.pairs.image_size == 0
                                  ? "the visual branch needs a pair file with images (gala-pairs --camera)"
                                  : "pair file images are " + std::to_string(set.pairs.image_size) +
                                        " pixels, data.image_size is " + std::to_string(config.data.sampler.image_size),
                              ErrorContext{.path = config.data.fixed_pairs, .field = "/data/image_size"});
    }
    m.num_points = set.pairs.num_points;
    m.manifest_hash = set.description.value("dataset_manifest_hash", "");
    m.fixed = std::move(set);
  } else {
    GALA_ASSIGN_OR_RETURN(m.sampler, open_sampler(config.data));
    m.num_points = m.sampler->num_points();
    m.manifest_hash = data_manifest_hash(config.data);
  }
  set_determinism(config, m.device);
  try {
    m.model = detail::Lam(config.model, m.num_points, m.image_size(), config.seed);
  } catch (const std::exception& e) {
    return invalid_argument(std::string("cannot build the model: ") + e.what(), ErrorContext{.field = "/model"});
  }
  m.model->to(m.device);
  m.optimizer = std::make_unique<torch::optim::Adam>(
      m.model->parameters(),
      torch::optim::AdamOptions(config.train.learning_rate).weight_decay(config.train.weight_decay));
  if (m.world > 1) {
    GALA_ASSIGN_OR_RETURN(m.comm, detail::Communicator::connect(distributed));
    GALA_RETURN_IF_ERROR(m.check_ranks_agree());
    if (m.sampler) {
      std::set<std::string> names;
      for (int64_t e = 0; e < m.sampler->num_episodes(); ++e) names.insert(m.sampler->embodiment(e));
      m.embodiment_names.assign(names.begin(), names.end());
    }
  }
  m.start_loader();
  return t;
}

Status Trainer::resume(const std::string& path) {
  Impl& m = *impl_;
  GALA_ASSIGN_OR_RETURN(auto archive, open_archive(path));
  GALA_ASSIGN_OR_RETURN(const json meta, read_meta(archive, path));
  const json old_model = meta["config"].value("model", json::object());
  const json new_model = m.config.source.value("model", json::object());
  if (old_model != new_model)
    return invalid_argument("the checkpoint's model section differs from the configuration's",
                            ErrorContext{.path = path, .field = "/model"});
  if (meta.value("manifest_hash", "") != m.manifest_hash)
    return invalid_argument("dataset manifest hash " + m.manifest_hash + " differs from the checkpoint's " +
                                meta.value("manifest_hash", ""),
                            ErrorContext{.path = path, .field = "manifest_hash"});
  try {
    torch::serialize::InputArchive model_archive, optim_archive;
    archive.read("model", model_archive);
    archive.read("optimizer", optim_archive);
    m.model->load(model_archive);
    m.model->to(m.device);
    m.optimizer->load(optim_archive);
  } catch (const std::exception& e) {
    return data_loss(std::string("cannot restore the checkpoint: ") + e.what(), ErrorContext{.path = path});
  }
  m.step = meta.value("step", int64_t(0));
  m.total_restarts = meta.value("total_restarts", int64_t(0));
  if (m.comm) {
    // every rank must continue from the same step (the same checkpoint file)
    const auto steps = m.comm->gather(torch::tensor({double(m.step)}, torch::kDouble));
    for (int r = 1; r < m.world; ++r)
      if (steps[size_t(r)].item<double>() != double(m.step))
        return invalid_argument(fmt::format("rank {} resumes from step {}, rank 0 from step {}", r,
                                            int64_t(steps[size_t(r)].item<double>()), m.step),
                                ErrorContext{.path = path, .field = "step"});
  }
  m.start_loader();
  return Status::ok();
}

Status Trainer::save_checkpoint(const std::string& path) const {
  const Impl& m = *impl_;
  torch::serialize::OutputArchive root, model_archive, optim_archive;
  m.model->save(model_archive);
  m.optimizer->save(optim_archive);
  root.write("model", model_archive);
  root.write("optimizer", optim_archive);
  root.write("meta", c10::IValue(m.meta().dump()));
  return save_archive(root, path);
}

Result<StepStats> Trainer::step() {
  Impl& m = *impl_;
  const auto t0 = Clock::now();
  const double comm_before = m.comm ? m.comm->seconds() : 0.0;
  StepStats st;
  GALA_ASSIGN_OR_RETURN(const pairs::PairBatch batch, m.next_batch(&st.data_wait_s));
  m.count_pairs(batch, &st);
  const auto& mc = m.config.model;
  const detail::LamInputs t = to_tensors(batch, m.device, mc.visual.enabled);
  // train.grad_accumulation: the step's pairs in K consecutive micro-batches of B / K
  const int K = m.config.train.grad_accumulation;
  const int64_t micro = batch.size / K;
  std::vector<detail::LamInputs> parts;
  if (K == 1) {
    parts.push_back(t);
  } else {
    const auto part = [&](const torch::Tensor& x, int j) { return x.defined() ? x.narrow(0, j * micro, micro) : x; };
    for (int j = 0; j < K; ++j)
      parts.push_back({part(t.start, j), part(t.goal, j), part(t.valid, j), part(t.language, j), part(t.start_image, j),
                       part(t.goal_image, j), part(t.image_valid, j)});
  }
  const bool restart_now = mc.restart_every > 0 && (m.step + 1) % mc.restart_every == 0;
  m.model->train();
  const int64_t directions = mc.bidirectional ? 2 : 1;
  // the first step's codebooks start from the encoder outputs of all its pairs (every rank's)
  {
    const detail::AutocastScope autocast(m.config.train.precision, m.device);
    m.model->initialise_codebooks(parts,
                                  [&](const torch::Tensor& rows) { return m.rows_of_all_ranks(rows, directions); });
  }
  m.optimizer->zero_grad();
  // every micro-batch sees the codebooks from before the step; each loss is a mean over
  // its B / K pairs, so the sum of loss / K has the full batch's mean gradient
  torch::Tensor total, rec_forward, rec_backward, commitment;
  torch::Tensor image_rec_forward, image_rec_backward, visual_commitment, visual_codebook_loss;
  std::vector<torch::Tensor> codes, z_flat, visual_codes, visual_z_flat;
  const auto add = [&](torch::Tensor& sum, const torch::Tensor& x) {
    const auto v = K == 1 ? x.detach() : x.detach() / double(K);
    sum = sum.defined() ? sum + v : v;
  };
  for (const detail::LamInputs& p : parts) {
    const detail::LamOutput out = [&] {
      // train.precision bf16: the forward pass under autocast, the backward outside it
      const detail::AutocastScope autocast(m.config.train.precision, m.device);
      return m.model->forward(p, true);
    }();
    (K == 1 ? out.total : out.total / double(K)).backward();
    add(total, out.total);
    add(rec_forward, out.rec_forward);
    add(rec_backward, out.rec_backward);
    add(commitment, out.commitment);
    add(image_rec_forward, out.image_rec_forward);
    add(image_rec_backward, out.image_rec_backward);
    add(visual_commitment, out.visual_commitment);
    add(visual_codebook_loss, out.visual_codebook_loss);
    if (mc.point_clouds) {
      codes.push_back(out.codes);
      if (restart_now) z_flat.push_back(out.z_flat);
    }
    if (mc.visual.enabled) {
      visual_codes.push_back(out.visual_codes);
      if (restart_now) visual_z_flat.push_back(out.visual_z_flat);
    }
  }
  // assignments per code, for the log's perplexity and usage
  torch::Tensor hist, visual_hist;
  if (mc.point_clouds) hist = m.code_histogram(codes, mc.codebook_size);
  if (mc.visual.enabled) visual_hist = m.code_histogram(visual_codes, mc.visual.codebook_size);
  if (m.comm) {
    // data-parallel: each rank's gradient is the mean over its B / W pairs, so the step's
    // is their mean over ranks; codebook statistics are sums, so they add up; the losses
    // of the log are means over the ranks' equal shares; code histograms and pair counts
    // add up. One collective for all of it: every collective waits for the slowest rank.
    std::vector<torch::Tensor> grads, stats;
    for (const auto& p : m.model->parameters())
      if (p.grad().defined()) grads.push_back(p.grad());
    for (const detail::VectorQuantizer& q : {m.model->quantizer, m.model->visual_quantizer}) {
      if (!q) continue;  // a branch the model lacks
      if (q->pending_count.defined()) stats.push_back(q->pending_count);
      if (q->pending_sum.defined()) stats.push_back(q->pending_sum);
    }
    auto losses = torch::stack({total, rec_forward, rec_backward, commitment, image_rec_forward, image_rec_backward,
                                visual_commitment, visual_codebook_loss})
                      .to(torch::kFloat);
    // the log's figures travel with the gradients, on their device
    const auto& on = losses.device();
    torch::Tensor counts = m.pair_counts(st).to(on);
    if (hist.defined()) hist = hist.to(on);
    if (visual_hist.defined()) visual_hist = visual_hist.to(on);
    std::vector<torch::Tensor> all = grads;
    all.insert(all.end(), stats.begin(), stats.end());
    all.push_back(losses);
    for (const torch::Tensor& x : {counts, hist, visual_hist})
      if (x.defined() && x.numel() > 0) all.push_back(x);
    m.comm->sum(all);
    m.set_pair_counts(counts, &st);
    const double w = m.world;
    for (auto& g : grads) g.div_(w);
    losses.div_(w);
    total = losses[0], rec_forward = losses[1], rec_backward = losses[2], commitment = losses[3];
    image_rec_forward = losses[4], image_rec_backward = losses[5], visual_commitment = losses[6];
    visual_codebook_loss = losses[7];
  }
  // once per step: the EMA step from all micro-batches' statistics, the clip of the
  // accumulated gradient, the optimiser step and the dead-code restarts
  m.model->apply_codebook_updates();
  // grad_clip 0: no clip (the factor min(1, ∞) is 1), only the norm
  const double clip = m.config.train.grad_clip > 0 ? m.config.train.grad_clip : std::numeric_limits<double>::infinity();
  st.grad_norm = torch::nn::utils::clip_grad_norm_(m.model->parameters(), clip);
  st.learning_rate = learning_rate_at(m.config.train, m.step);
  for (auto& group : m.optimizer->param_groups())
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(st.learning_rate);
  m.optimizer->step();
  st.point_clouds = mc.point_clouds;
  st.visual = mc.visual.enabled;
  if (mc.point_clouds) {
    if (restart_now) {
      st.dead_restarts =
          m.model->quantizer->restart_dead(m.rows_of_all_ranks(detail::merge_rows(z_flat, directions), directions),
                                           mc.dead_code_threshold,
                                           rng_key(m.config.seed, "restart", m.step, -1, Purpose::kModelInit));
    }
    const CodeUsage u = code_usage(hist);
    st.perplexity = u.perplexity;
    st.codes_used = u.used;
    st.usage = double(u.used) / mc.codebook_size;
    st.rec_forward = rec_forward.item<double>();
    st.rec_backward = rec_backward.item<double>();
    st.commitment = commitment.item<double>();
  }
  if (mc.visual.enabled) {
    if (restart_now) {
      st.visual_dead_restarts = m.model->visual_quantizer->restart_dead(
          m.rows_of_all_ranks(detail::merge_rows(visual_z_flat, directions), directions), mc.dead_code_threshold,
          rng_key(m.config.seed, "restart_visual", m.step, -1, Purpose::kModelInit));
    }
    const CodeUsage u = code_usage(visual_hist);
    st.visual_perplexity = u.perplexity;
    st.visual_codes_used = u.used;
    st.visual_usage = double(u.used) / mc.visual.codebook_size;
    st.image_rec_forward = image_rec_forward.item<double>();
    st.image_rec_backward = image_rec_backward.item<double>();
    st.visual_commitment = visual_commitment.item<double>();
    st.visual_codebook_loss = visual_codebook_loss.item<double>();
  }
  m.total_restarts += st.dead_restarts + st.visual_dead_restarts;
  st.loss = total.item<double>();
  st.batch_size = batch.size * m.world;
  st.total_restarts = m.total_restarts;
  ++m.step;
  st.step = m.step;
  st.step_s = seconds_since(t0);
  st.comm_s = m.comm ? m.comm->seconds() - comm_before : 0.0;
  if (!std::isfinite(st.loss))
    return internal_error("loss is not finite at step " + std::to_string(m.step) + " (lower train.learning_rate?)");
  return st;
}

Status Trainer::run(bool quiet) {
  Impl& m = *impl_;
  const auto& c = m.config;
  if (c.output.empty()) return invalid_argument("configuration has no output folder", ErrorContext{.field = "/output"});
  // data-parallel: rank 0 writes the log and the checkpoints, every rank steps
  const bool writes = m.writes();
  quiet = quiet || !writes;
  const std::string log_path = (fs::path(c.output) / "log.jsonl").string();
  std::ofstream jsonl;
  if (writes) {
    std::error_code ec;
    fs::create_directories(fs::path(c.output) / "checkpoints", ec);
    if (ec) return io_error("cannot create the output folder: " + ec.message(), ErrorContext{.path = c.output});
    remove_stale_temporaries((fs::path(c.output) / "checkpoints").string());  // a killed run's partial checkpoint
    if (m.step > 0 && fs::exists(log_path)) {
      // resumed: keep the log's lines up to the checkpoint's step, drop those after it
      std::ifstream in(log_path);
      std::string line, kept;
      while (std::getline(in, line)) {
        const auto j = json::parse(line, nullptr, false);
        if (!j.is_discarded() && j.value("step", int64_t(0)) <= m.step) kept += line + "\n";
      }
      in.close();
      GALA_RETURN_IF_ERROR(write_file_atomic(log_path, kept));
    }
    jsonl.open(log_path, m.step > 0 ? std::ios::app : std::ios::trunc);
    if (!jsonl) return io_error("cannot open the log for writing", ErrorContext{.path = log_path});
  }
  if (!quiet)
    log::info("training {} parameters on {}{} for {} steps (batch {}{}{}, {} points per cloud), from step {}",
              num_parameters(), m.device.str(), m.world > 1 ? fmt::format(" in each of {} processes", m.world) : "",
              c.train.steps, c.train.batch_size,
              m.world > 1 ? fmt::format(", {} per process", m.local_batch()) : std::string(),
              c.train.grad_accumulation > 1 ? fmt::format(" in {} micro-batches of {}", c.train.grad_accumulation,
                                                          m.local_batch() / c.train.grad_accumulation)
                                            : std::string(),
              m.num_points, m.step);
  double window_s = 0, window_wait = 0;
  while (m.step < c.train.steps) {
    GALA_ASSIGN_OR_RETURN(const StepStats st, step());
    if (writes) jsonl << st.to_json().dump() << '\n';
    window_s += st.step_s;
    window_wait += st.data_wait_s;
    if (!quiet && (st.step % c.train.log_every == 0 || st.step == c.train.steps)) {
      std::string branches;
      if (st.point_clouds)
        branches += fmt::format(" rec {:.5f}/{:.5f} commit {:.5f} perplexity {:.1f} usage {:.0f}%", st.rec_forward,
                                st.rec_backward, st.commitment, st.perplexity, 100 * st.usage);
      if (st.visual)
        branches += fmt::format(" image {:.5f}/{:.5f} visual perplexity {:.1f} usage {:.0f}%", st.image_rec_forward,
                                st.image_rec_backward, st.visual_perplexity, 100 * st.visual_usage);
      log::info("step {}: loss {:.5f}{} restarts {} {:.1f} pairs/s data wait {:.1f}%", st.step, st.loss, branches,
                st.total_restarts, window_s > 0 ? c.train.log_every * c.train.batch_size / window_s : 0.0,
                window_s > 0 ? 100 * window_wait / window_s : 0.0);
      window_s = window_wait = 0;
    }
    if (writes && c.train.checkpoint_every > 0 && st.step % c.train.checkpoint_every == 0) {
      // the log reaches the disk before the checkpoint that a resume starts from, so a
      // run killed after it keeps every line up to that step
      jsonl.flush();
      if (!jsonl) return io_error("cannot write the log", ErrorContext{.path = log_path});
      char name[64];
      std::snprintf(name, sizeof name, "step-%08lld.pt", static_cast<long long>(st.step));
      GALA_RETURN_IF_ERROR(save_checkpoint((fs::path(c.output) / "checkpoints" / name).string()));
    }
  }
  if (writes) {
    jsonl.flush();
    GALA_RETURN_IF_ERROR(save_checkpoint((fs::path(c.output) / "checkpoints" / "final.pt").string()));
    if (!quiet) log::info("wrote {}", (fs::path(c.output) / "checkpoints" / "final.pt").string());
  }
  // every rank returns once the final checkpoint is written (a launcher that waits for
  // all ranks then finds it)
  if (m.comm) m.comm->barrier();
  return Status::ok();
}

Result<CheckpointInfo> read_checkpoint_info(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(auto archive, open_archive(path));
  GALA_ASSIGN_OR_RETURN(const json meta, read_meta(archive, path));
  CheckpointInfo info;
  info.step = meta.value("step", int64_t(0));
  info.num_points = meta.value("num_points", 0);
  info.image_size = meta.value("image_size", 0);
  info.manifest_hash = meta.value("manifest_hash", "");
  info.config = meta.value("config", json::object());
  return info;
}

struct LatentEncoder::Impl {
  TrainConfig config;
  CheckpointInfo info;
  torch::Device device{torch::kCPU};
  detail::Lam model{nullptr};
};

LatentEncoder::LatentEncoder() : impl_(std::make_unique<Impl>()) {}
LatentEncoder::~LatentEncoder() = default;
bool LatentEncoder::has_geometric() const { return impl_->config.model.point_clouds; }
bool LatentEncoder::has_visual() const { return impl_->config.model.visual.enabled; }
int LatentEncoder::codes_per_pair() const {
  return has_geometric() ? impl_->config.model.latent_tokens * (impl_->config.model.uemr ? 1 : 2) : 0;
}
int LatentEncoder::codebook_size() const { return has_geometric() ? impl_->config.model.codebook_size : 0; }
int LatentEncoder::visual_codes_per_pair() const { return has_visual() ? impl_->config.model.visual.latent_tokens : 0; }
int LatentEncoder::visual_codebook_size() const { return has_visual() ? impl_->config.model.visual.codebook_size : 0; }
namespace {
std::vector<float> to_vector(const torch::Tensor& t) {
  const auto c = t.detach().to(torch::kCPU).to(torch::kFloat).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}
}  // namespace
std::vector<float> LatentEncoder::codebook() const {
  return has_geometric() ? to_vector(impl_->model->quantizer->codebook) : std::vector<float>{};
}
std::vector<float> LatentEncoder::visual_codebook() const {
  return has_visual() ? to_vector(impl_->model->visual_quantizer->codebook) : std::vector<float>{};
}
int LatentEncoder::num_points() const { return impl_->info.num_points; }
int LatentEncoder::image_size() const { return impl_->info.image_size; }
const TrainConfig& LatentEncoder::config() const { return impl_->config; }
const CheckpointInfo& LatentEncoder::info() const { return impl_->info; }

Result<std::unique_ptr<LatentEncoder>> LatentEncoder::load(const std::string& path, int threads) {
  std::unique_ptr<LatentEncoder> e(new LatentEncoder());
  Impl& m = *e->impl_;
  GALA_ASSIGN_OR_RETURN(m.info, read_checkpoint_info(path));
  GALA_ASSIGN_OR_RETURN(m.config, config_from_json(m.info.config, path));
  m.config.threads = threads;
  GALA_ASSIGN_OR_RETURN(m.device, pick_device(m.config.device == "cpu" ? "cpu" : "auto"));
  set_determinism(m.config, m.device);
  GALA_ASSIGN_OR_RETURN(auto archive, open_archive(path));
  try {
    m.model = detail::Lam(m.config.model, m.info.num_points, m.info.image_size, m.config.seed);
    torch::serialize::InputArchive model_archive;
    archive.read("model", model_archive);
    m.model->load(model_archive);
    m.model->to(m.device);
    m.model->eval();
  } catch (const std::exception& ex) {
    return data_loss(std::string("cannot restore the model: ") + ex.what(), ErrorContext{.path = path});
  }
  return e;
}

Result<PairCodes> LatentEncoder::encode(const pairs::PairBatch& batch) const {
  Impl& m = *impl_;  // inference does not change the model; torch's API is not const
  if (batch.num_points != m.info.num_points)
    return invalid_argument("batch has " + std::to_string(batch.num_points) + " points per cloud, the model " +
                            std::to_string(m.info.num_points));
  if (has_visual() && batch.image_size != m.info.image_size)
    return invalid_argument("batch has " + std::to_string(batch.image_size) + "-pixel images, the model " +
                            std::to_string(m.info.image_size));
  PairCodes out;
  if (batch.size == 0) return out;
  const detail::LamInputs t = to_tensors(batch, m.device, has_visual());
  const auto codes = [&] {
    const detail::AutocastScope autocast(m.config.train.precision, m.device);  // as trained
    return m.model->codes(t);
  }();
  const auto to_int = [](const torch::Tensor& c) {
    const auto x = c.to(torch::kCPU).to(torch::kInt).contiguous();
    return std::vector<int32_t>(x.data_ptr<int32_t>(), x.data_ptr<int32_t>() + x.numel());
  };
  if (codes.geometric.defined()) out.geometric = to_int(codes.geometric);
  if (codes.visual.defined()) out.visual = to_int(codes.visual);
  return out;
}

}  // namespace gala::train
