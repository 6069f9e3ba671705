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

#include <fmt/format.h>

#include "core/file.h"
#include "core/hash.h"
#include "core/log.h"
#include "core/rng.h"
#include "pairs/loader.h"
#include "pairs/pair_file.h"
#include "shard/reader.h"
#include "train/model_impl.h"

namespace gala::train {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr const char* kCheckpointFormat = "gala-lam-checkpoint";

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

Result<torch::Device> pick_device(const std::string& name) {
  if (name == "cpu") return torch::Device(torch::kCPU);
  if (torch::cuda::is_available()) {
    // cuBLAS needs a fixed workspace for deterministic matrix products; it must be set
    // before the first CUDA call (a value the user exported wins)
    ::setenv("CUBLAS_WORKSPACE_CONFIG", ":4096:8", /*overwrite=*/0);
    return torch::Device(torch::kCUDA);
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
CodeUsage code_usage(const torch::Tensor& codes, int codebook_size) {
  const auto hist = torch::bincount(codes.reshape({-1}).to(torch::kCPU), {}, codebook_size).to(torch::kDouble);
  const auto p = hist / hist.sum();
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
            {"data_wait_share", step_s > 0 ? data_wait_s / step_s : 0.0}});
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

  void start_loader() {
    if (!sampler) return;
    loader.reset();
    loader = std::make_unique<pairs::PairLoader>(*sampler, pairs::LoaderOptions{.batch_size = config.train.batch_size,
                                                                                .first_batch = step,
                                                                                .threads = config.data.loader_threads,
                                                                                .capacity = config.data.prefetch});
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
    const int B = config.train.batch_size;
    // images only for a visual model (a version-2 pair file; create() checked the size)
    const int image_size = config.model.visual.enabled ? all.image_size : 0;
    b.resize(B, all.num_points, image_size);
    for (int i = 0; i < B; ++i) {
      const int src = int((step * B + i) % all.size);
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

  // the batch's pairs per embodiment and, with data.datasets, per entry (sampled pairs
  // only: a pair file's records name no embodiment)
  void count_pairs(const pairs::PairBatch& batch, StepStats* st) const {
    if (!sampler) return;
    for (const pairs::PairInfo& info : batch.info) {
      ++st->embodiments[sampler->embodiment(info.spec.episode)];
      if (!config.data.datasets.empty()) ++st->datasets[config.data.datasets[size_t(info.spec.dataset)].name];
    }
  }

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

Result<std::unique_ptr<Trainer>> Trainer::create(const TrainConfig& config) {
  std::unique_ptr<Trainer> t(new Trainer());
  Impl& m = *t->impl_;
  m.config = config;
  GALA_ASSIGN_OR_RETURN(m.device, pick_device(config.device));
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
  // the first step's codebooks start from the encoder outputs of all its pairs
  m.model->initialise_codebooks(parts);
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
    const detail::LamOutput out = m.model->forward(p, true);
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
  const int64_t directions = mc.bidirectional ? 2 : 1;
  st.point_clouds = mc.point_clouds;
  st.visual = mc.visual.enabled;
  if (mc.point_clouds) {
    if (restart_now) {
      st.dead_restarts =
          m.model->quantizer->restart_dead(detail::merge_rows(z_flat, directions), mc.dead_code_threshold,
                                           rng_key(m.config.seed, "restart", m.step, -1, Purpose::kModelInit));
    }
    const CodeUsage u = code_usage(torch::cat(codes), mc.codebook_size);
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
          detail::merge_rows(visual_z_flat, directions), mc.dead_code_threshold,
          rng_key(m.config.seed, "restart_visual", m.step, -1, Purpose::kModelInit));
    }
    const CodeUsage u = code_usage(torch::cat(visual_codes), mc.visual.codebook_size);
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
  st.batch_size = batch.size;
  st.total_restarts = m.total_restarts;
  ++m.step;
  st.step = m.step;
  st.step_s = seconds_since(t0);
  if (!std::isfinite(st.loss))
    return internal_error("loss is not finite at step " + std::to_string(m.step) + " (lower train.learning_rate?)");
  return st;
}

Status Trainer::run(bool quiet) {
  Impl& m = *impl_;
  const auto& c = m.config;
  if (c.output.empty()) return invalid_argument("configuration has no output folder", ErrorContext{.field = "/output"});
  std::error_code ec;
  fs::create_directories(fs::path(c.output) / "checkpoints", ec);
  if (ec) return io_error("cannot create the output folder: " + ec.message(), ErrorContext{.path = c.output});
  remove_stale_temporaries((fs::path(c.output) / "checkpoints").string());  // a killed run's partial checkpoint
  const std::string log_path = (fs::path(c.output) / "log.jsonl").string();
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
  std::ofstream jsonl(log_path, m.step > 0 ? std::ios::app : std::ios::trunc);
  if (!jsonl) return io_error("cannot open the log for writing", ErrorContext{.path = log_path});
  if (!quiet)
    log::info("training {} parameters on {} for {} steps (batch {}{}, {} points per cloud), from step {}",
              num_parameters(), m.device.str(), c.train.steps, c.train.batch_size,
              c.train.grad_accumulation > 1 ? fmt::format(" in {} micro-batches of {}", c.train.grad_accumulation,
                                                          c.train.batch_size / c.train.grad_accumulation)
                                            : std::string(),
              m.num_points, m.step);
  double window_s = 0, window_wait = 0;
  while (m.step < c.train.steps) {
    GALA_ASSIGN_OR_RETURN(const StepStats st, step());
    jsonl << st.to_json().dump() << '\n';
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
    if (c.train.checkpoint_every > 0 && st.step % c.train.checkpoint_every == 0) {
      // the log reaches the disk before the checkpoint that a resume starts from, so a
      // run killed after it keeps every line up to that step
      jsonl.flush();
      if (!jsonl) return io_error("cannot write the log", ErrorContext{.path = log_path});
      char name[64];
      std::snprintf(name, sizeof name, "step-%08lld.pt", static_cast<long long>(st.step));
      GALA_RETURN_IF_ERROR(save_checkpoint((fs::path(c.output) / "checkpoints" / name).string()));
    }
  }
  jsonl.flush();
  GALA_RETURN_IF_ERROR(save_checkpoint((fs::path(c.output) / "checkpoints" / "final.pt").string()));
  if (!quiet) log::info("wrote {}", (fs::path(c.output) / "checkpoints" / "final.pt").string());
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
  const auto codes = m.model->codes(t);
  const auto to_int = [](const torch::Tensor& c) {
    const auto x = c.to(torch::kCPU).to(torch::kInt).contiguous();
    return std::vector<int32_t>(x.data_ptr<int32_t>(), x.data_ptr<int32_t>() + x.numel());
  };
  if (codes.geometric.defined()) out.geometric = to_int(codes.geometric);
  if (codes.visual.defined()) out.visual = to_int(codes.visual);
  return out;
}

}  // namespace gala::train
