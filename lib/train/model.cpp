// The reference latent-action model in libtorch: local-grouping PointNet encoder,
// spatiotemporal transformer, EMA-VQ codebook, start-conditioned decoder, Chamfer loss.
#include <malloc.h>

#include <cstring>
#include <stdexcept>

#include "core/rng.h"
#include "train/model_impl.h"
#include "train/ops.h"

namespace gala::train {
namespace detail {

AutocastScope::AutocastScope(const std::string& precision, const torch::Device& device) {
  if (precision != "bf16") return;
  active_ = true;
  type_ = device.type();
  // torch 2 keys autocast by device type; 1.13 has one switch for CUDA and one for the CPU
#if TORCH_VERSION_MAJOR >= 2
  was_enabled_ = at::autocast::is_autocast_enabled(type_);
  was_dtype_ = at::autocast::get_autocast_dtype(type_);
  at::autocast::set_autocast_dtype(type_, at::kBFloat16);
  at::autocast::set_autocast_enabled(type_, true);
#else
  if (type_ == c10::DeviceType::CUDA) {
    was_enabled_ = at::autocast::is_enabled();
    was_dtype_ = at::autocast::get_autocast_gpu_dtype();
    at::autocast::set_autocast_gpu_dtype(at::kBFloat16);
    at::autocast::set_enabled(true);
  } else {
    was_enabled_ = at::autocast::is_cpu_enabled();
    was_dtype_ = at::autocast::get_autocast_cpu_dtype();
    at::autocast::set_autocast_cpu_dtype(at::kBFloat16);
    at::autocast::set_cpu_enabled(true);
  }
#endif
  at::autocast::increment_nesting();
}

AutocastScope::~AutocastScope() {
  if (!active_) return;
  // the bfloat16 copies of the weights are cached for one forward pass only
  if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
#if TORCH_VERSION_MAJOR >= 2
  at::autocast::set_autocast_enabled(type_, was_enabled_);
  at::autocast::set_autocast_dtype(type_, was_dtype_);
#else
  if (type_ == c10::DeviceType::CUDA) {
    at::autocast::set_enabled(was_enabled_);
    at::autocast::set_autocast_gpu_dtype(was_dtype_);
  } else {
    at::autocast::set_cpu_enabled(was_enabled_);
    at::autocast::set_autocast_cpu_dtype(was_dtype_);
  }
#endif
}

torch::Tensor masked_chamfer(const torch::Tensor& a_in, const torch::Tensor& am, const torch::Tensor& b_in,
                             const torch::Tensor& bm) {
  Float32Region fp32;
  const auto a = a_in.to(torch::kFloat), b = b_in.to(torch::kFloat);
  const auto d = (a.pow(2).sum(-1).unsqueeze(2) + b.pow(2).sum(-1).unsqueeze(1) - 2 * torch::bmm(a, b.transpose(1, 2)))
                     .clamp_min(0);
  constexpr double kFar = 1e30;
  const auto ab = (d + (1 - bm).unsqueeze(1) * kFar).amin(2);  // (B, N) nearest valid b
  const auto ba = (d + (1 - am).unsqueeze(2) * kFar).amin(1);  // (B, M) nearest valid a
  const auto na = am.sum(1), nb = bm.sum(1);
  const auto both = ((na > 0) & (nb > 0)).to(a.dtype());
  const auto cd = (ab * am).sum(1) / na.clamp_min(1) + (ba * bm).sum(1) / nb.clamp_min(1);
  return cd * both;
}

PointEncoderImpl::PointEncoderImpl(const ModelConfig& c, int n)
    : centroids(std::min(c.centroids, n)), neighbours(std::min(c.neighbours, n)), num_points(n) {
  // strided centroids: the sampler's subsets are random, and stored clouds interleave parts
  std::vector<int64_t> idx;
  for (int i = 0; i < centroids; ++i) idx.push_back(int64_t(i) * n / centroids);
  centroid_index = register_buffer("centroid_index", torch::tensor(idx, torch::kLong));
  const int w = c.encoder_width;
  local = register_module("local",
                          torch::nn::Sequential(torch::nn::Linear(3, w), torch::nn::ReLU(), torch::nn::Linear(w, w),
                                                torch::nn::ReLU(), torch::nn::Linear(w, w)));
  position = register_module("position", torch::nn::Linear(3, w));
}

torch::Tensor PointEncoderImpl::forward(const torch::Tensor& p) {
  const int64_t B = p.size(0), N = p.size(1);
  const auto cent = p.index_select(1, centroid_index);  // (B, M, 3)
  torch::Tensor knn;
  {
    Float32Region fp32;  // the neighbours of a centroid, in float32 under any autocast
    const auto d =
        cent.pow(2).sum(-1).unsqueeze(2) + p.pow(2).sum(-1).unsqueeze(1) - 2 * torch::bmm(cent, p.transpose(1, 2));
    knn = std::get<1>(d.topk(neighbours, -1, /*largest=*/false, /*sorted=*/true));  // (B, M, k)
  }
  const auto grouped =
      p.gather(1, knn.reshape({B, -1, 1}).expand({B, centroids * neighbours, 3})).view({B, centroids, neighbours, 3});
  // groups are ~0.1 units across in the unit ball: scale relative offsets up to O(1)
  const auto rel = (grouped - cent.unsqueeze(2)) * 10.0;
  (void)N;
  return std::get<0>(local->forward(rel).max(2)) + position->forward(cent);
}

VectorQuantizerImpl::VectorQuantizerImpl(int k, int d, double dec, double eps, bool use_ema)
    : codes(k), dim(d), decay(dec), epsilon(eps), ema(use_ema) {
  codebook =
      ema ? register_buffer("codebook", torch::randn({k, d})) : register_parameter("codebook", torch::randn({k, d}));
  ema_count = register_buffer("ema_count", torch::ones({k}));
  ema_sum = register_buffer("ema_sum", codebook.detach().clone());
  initialised = register_buffer("initialised", torch::zeros({1}, torch::kLong));
}

VectorQuantizerImpl::Output VectorQuantizerImpl::forward(const torch::Tensor& z, bool update) {
  // code choice, EMA statistics and the VQ losses in float32 under any autocast
  Float32Region fp32;
  const auto flat = z.reshape({-1, dim}).to(torch::kFloat);
  if (update && initialised.item<int64_t>() == 0) initialise(flat.detach());
  torch::Tensor idx;
  {
    torch::NoGradGuard no_grad;  // the choice of code carries no gradient
    const auto cb = codebook.detach();
    const auto fd = flat.detach();
    const auto dist = fd.pow(2).sum(1, true) - 2 * fd.matmul(cb.t()) + cb.pow(2).sum(1).unsqueeze(0);
    idx = dist.argmin(1);
  }
  // with a learned codebook q keeps its gradient (the codebook loss below)
  const auto q = codebook.index_select(0, idx);
  if (update) {
    // deferred: the codebook of this forward pass stays the one before the step
    torch::NoGradGuard no_grad;
    const auto onehot = torch::one_hot(idx, codes).to(flat.scalar_type());
    const auto count = onehot.sum(0);
    pending_count = pending_count.defined() ? pending_count + count : count;
    if (ema) {
      const auto sum = onehot.t().matmul(flat.detach());
      pending_sum = pending_sum.defined() ? pending_sum + sum : sum;
    }
  }
  Output out;
  out.commitment = (flat - q.detach()).pow(2).mean();
  out.codebook_loss = ema ? torch::zeros({}, flat.options()) : (flat.detach() - q).pow(2).mean();
  out.quantized = (flat + (q.detach() - flat).detach()).view(z.sizes());
  auto shape = z.sizes().vec();
  shape.pop_back();
  out.codes = idx.view(shape);
  return out;
}

void VectorQuantizerImpl::apply_update() {
  if (!pending_count.defined()) return;
  torch::NoGradGuard no_grad;
  ema_count.mul_(decay).add_(pending_count, 1 - decay);
  if (ema) {
    ema_sum.mul_(decay).add_(pending_sum, 1 - decay);
    const auto n = ema_count.sum();
    const auto smoothed = (ema_count + epsilon) / (n + codes * epsilon) * n;
    codebook.copy_(ema_sum / smoothed.unsqueeze(1));
  }
  pending_count = pending_sum = torch::Tensor();
}

void VectorQuantizerImpl::initialise(const torch::Tensor& z_flat) {
  restart_dead(z_flat, std::numeric_limits<double>::infinity(), init_key);
  initialised.fill_(1);
}

int VectorQuantizerImpl::restart_dead(const torch::Tensor& z_flat, double threshold, uint64_t key) {
  torch::NoGradGuard no_grad;
  const auto counts = ema_count.to(torch::kCPU).contiguous();
  const float* c = counts.data_ptr<float>();
  std::vector<int64_t> dead;
  for (int k = 0; k < codes; ++k)
    if (double(c[k]) < threshold) dead.push_back(k);
  if (dead.empty() || z_flat.size(0) == 0) return 0;
  // distinct rows where possible (partial Fisher–Yates), keyed so that runs repeat
  Rng rng(key);
  const int64_t n = z_flat.size(0);
  std::vector<int64_t> rows(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) rows[size_t(i)] = i;
  std::vector<int64_t> pick;
  for (size_t i = 0; i < dead.size(); ++i) {
    const size_t j = i % size_t(n);
    if (j == 0 && i > 0) {
      for (int64_t r = 0; r < n; ++r) rows[size_t(r)] = r;
    }
    std::swap(rows[j], rows[j + rng.below(uint64_t(n) - j)]);
    pick.push_back(rows[j]);
  }
  const auto dev = codebook.device();
  const auto di = torch::tensor(dead, torch::kLong).to(dev);
  // rows of a bfloat16 forward pass (train.precision bf16) become float32 codes
  const auto src = z_flat.index_select(0, torch::tensor(pick, torch::kLong).to(z_flat.device())).to(dev).to(codebook.scalar_type());
  codebook.index_copy_(0, di, src);
  ema_sum.index_copy_(0, di, src);
  ema_count.index_fill_(0, di, 1.0);
  return int(dead.size());
}

DecoderImpl::DecoderImpl(const ModelConfig& c) {
  const int w = c.decoder_width;
  point = register_module("point", torch::nn::Sequential(torch::nn::Linear(3, w), torch::nn::ReLU(),
                                                         torch::nn::Linear(w, w), torch::nn::ReLU()));
  condition = register_module("condition", torch::nn::Linear(c.latent_tokens * c.code_dim, w));
  torch::nn::Linear last(w, 3);
  {
    // start by predicting no motion: P̂_g = P_s
    torch::NoGradGuard no_grad;
    last->weight.mul_(0.01);
    last->bias.zero_();
  }
  head = register_module("head", torch::nn::Sequential(torch::nn::Linear(3 * w, w), torch::nn::ReLU(),
                                                       torch::nn::Linear(w, w), torch::nn::ReLU(), last));
}

torch::Tensor DecoderImpl::forward(const torch::Tensor& start, const torch::Tensor& latent) {
  const auto f = point->forward(start);  // (R, N, W)
  const auto g = std::get<0>(f.max(1, true)).expand_as(f);
  const auto c = condition->forward(latent).unsqueeze(1).expand_as(f);
  return start + head->forward(torch::cat({f, g, c}, -1));
}

namespace {

torch::nn::Conv2d conv_down(int in, int out) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 4).stride(2).padding(1));
}
torch::nn::ConvTranspose2d conv_up(int in, int out) {
  return torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(in, out, 4).stride(2).padding(1));
}

}  // namespace

ImageEncoderImpl::ImageEncoderImpl(const VisualConfig& c) {
  const int w = c.width;
  net = register_module("net", torch::nn::Sequential(conv_down(3, w), torch::nn::ReLU(), conv_down(w, 2 * w),
                                                     torch::nn::ReLU(), conv_down(2 * w, 2 * w)));
}

torch::Tensor ImageEncoderImpl::forward(const torch::Tensor& images) {
  const auto f = net->forward(images - 0.5);  // (B, C, S/8, S/8)
  return f.flatten(2).transpose(1, 2);        // (B, T, C)
}

ImageDecoderImpl::ImageDecoderImpl(const VisualConfig& c) {
  const int w = c.width;
  down1 = register_module("down1", torch::nn::Sequential(conv_down(3, w), torch::nn::ReLU()));
  down2 = register_module("down2", torch::nn::Sequential(conv_down(w, 2 * w), torch::nn::ReLU()));
  down3 = register_module("down3", torch::nn::Sequential(conv_down(2 * w, 2 * w), torch::nn::ReLU()));
  condition = register_module("condition", torch::nn::Linear(c.latent_tokens * c.code_dim, 2 * w));
  up3 = register_module("up3", torch::nn::Sequential(conv_up(2 * w, 2 * w), torch::nn::ReLU()));
  up2 = register_module("up2", torch::nn::Sequential(conv_up(2 * w, w), torch::nn::ReLU()));
  up1 = register_module("up1", conv_up(w, 3));
  {
    // start by predicting no change: Î_g = I_s
    torch::NoGradGuard no_grad;
    up1->weight.mul_(0.01);
    up1->bias.zero_();
  }
}

torch::Tensor ImageDecoderImpl::forward(const torch::Tensor& start, const torch::Tensor& latent) {
  const auto d1 = down1->forward(start - 0.5);  // S/2
  const auto d2 = down2->forward(d1);           // S/4
  const auto d3 = down3->forward(d2);           // S/8
  const auto bottleneck = d3 + condition->forward(latent).unsqueeze(-1).unsqueeze(-1);
  const auto u3 = up3->forward(bottleneck) + d2;
  const auto u2 = up2->forward(u3) + d1;
  return start + up1->forward(u2);
}

LamImpl::LamImpl(const ModelConfig& c, int n, int image_side, uint64_t seed)
    : config(c), num_points(n), image_size(c.visual.enabled ? image_side : 0), groups(c.uemr ? 1 : 2) {
  if (c.point_clouds) {
    int width = c.encoder_width;
    if (!c.torchscript.empty()) {
      scripted = torch::jit::load(c.torchscript);
      scripted->eval();
      torch::NoGradGuard no_grad;
      const auto probe = scripted->forward({torch::zeros({1, n, 3})}).toTensor();
      if (probe.dim() != 3)
        throw std::runtime_error("torchscript encoder must return (B, T, C) tokens: " + c.torchscript);
      width = int(probe.size(2));
    } else {
      encoder = register_module("encoder", PointEncoder(c, n));
    }
    token_in = register_module("token_in", torch::nn::Linear(width, c.dim));
    type_embedding = register_parameter("type_embedding", torch::randn({4, c.dim}) * 0.02);
    queries = register_parameter("queries", torch::randn({c.latent_tokens, c.dim}) * 0.02);
  }
  if (c.language_buckets > 0) language = register_module("language", torch::nn::Embedding(c.language_buckets, c.dim));
  transformer = register_module(
      "transformer",
      torch::nn::TransformerEncoder(torch::nn::TransformerEncoderOptions(
          torch::nn::TransformerEncoderLayerOptions(c.dim, c.heads).dim_feedforward(2 * c.dim).dropout(0.0),
          c.layers)));
  if (c.point_clouds) {
    to_code = register_module("to_code", torch::nn::Linear(c.dim, c.code_dim));
    quantizer = register_module("quantizer", VectorQuantizer(c.codebook_size, c.code_dim, c.ema_decay, c.ema_epsilon));
    quantizer->init_key = rng_key(seed, "codebook", -1, -1, Purpose::kModelInit);
    decoder = register_module("decoder", Decoder(c));
  }
  if (c.visual.enabled) {
    const VisualConfig& v = c.visual;
    if (image_size < 8 || image_size % 8 != 0)
      throw std::runtime_error("image size must be a positive multiple of 8 pixels, not " + std::to_string(image_side));
    const auto zeros = torch::zeros({1, 3, image_size, image_size});
    torch::Tensor probe;
    if (!v.torchscript.empty()) {
      image_scripted = torch::jit::load(v.torchscript);
      image_scripted->eval();
      torch::NoGradGuard no_grad;
      probe = image_scripted->forward({zeros}).toTensor();
      if (probe.dim() != 3)
        throw std::runtime_error("torchscript image encoder must return (B, T, C) tokens: " + v.torchscript);
    } else {
      image_encoder = register_module("image_encoder", ImageEncoder(v));
      torch::NoGradGuard no_grad;
      probe = image_encoder->forward(zeros);
    }
    image_token_in = register_module("image_token_in", torch::nn::Linear(probe.size(2), c.dim));
    image_position = register_parameter("image_position", torch::randn({probe.size(1), c.dim}) * 0.02);
    image_type = register_parameter("image_type", torch::randn({2, c.dim}) * 0.02);
    visual_queries = register_parameter("visual_queries", torch::randn({v.latent_tokens, c.dim}) * 0.02);
    to_visual_code = register_module("to_visual_code", torch::nn::Linear(c.dim, v.code_dim));
    visual_quantizer = register_module(
        "visual_quantizer", VectorQuantizer(v.codebook_size, v.code_dim, c.ema_decay, c.ema_epsilon, /*ema=*/false));
    visual_quantizer->init_key = rng_key(seed, "visual_codebook", -1, -1, Purpose::kModelInit);
    image_decoder = register_module("image_decoder", ImageDecoder(v));
  }
}

torch::Tensor LamImpl::cloud_tokens(const torch::Tensor& clouds) {
  if (scripted) {
    torch::NoGradGuard no_grad;
    return scripted->forward({clouds}).toTensor().detach();
  }
  return encoder->forward(clouds);
}

torch::Tensor LamImpl::image_tokens(const torch::Tensor& images) {
  if (image_scripted) {
    torch::NoGradGuard no_grad;
    return image_scripted->forward({images}).toTensor().detach();
  }
  return image_encoder->forward(images);
}

Latents LamImpl::encode(const LamInputs& in) {
  const int64_t B = in.valid.size(0), D = config.dim;
  const int64_t P = config.point_clouds ? config.latent_tokens : 0;
  const int64_t V = visual() ? config.visual.latent_tokens : 0;
  const auto bool_opts = torch::TensorOptions().dtype(torch::kBool).device(in.valid.device());
  std::vector<torch::Tensor> body, body_pad;
  int64_t R = B;  // transformer rows: one per pair, or one per hand without UEMR
  if (config.point_clouds) {
    const int64_t N = in.start.size(2);
    // cloud order: start L, start R, goal L, goal R
    const auto clouds = torch::cat({in.start, in.goal}, 1).reshape({B * 4, N, 3});
    auto tok = token_in->forward(cloud_tokens(clouds));
    const int64_t M = tok.size(1);
    tok = tok.view({B, 4, M, D}) + type_embedding.view({1, 4, 1, D});
    const auto missing = (in.valid <= 0);                                                // (B, 2)
    const auto pad4 = torch::cat({missing, missing}, 1).unsqueeze(2).expand({B, 4, M});  // (B, 4, M)
    if (config.uemr) {
      body.push_back(tok.reshape({B, 4 * M, D}));
      body_pad.push_back(pad4.reshape({B, 4 * M}));
    } else {
      // one sequence per hand: its start and goal tokens
      const auto order = torch::tensor({0, 2, 1, 3}, torch::kLong).to(tok.device());
      body.push_back(tok.index_select(1, order).reshape({B * 2, 2 * M, D}));
      body_pad.push_back(pad4.index_select(1, order).reshape({B * 2, 2 * M}));
      R = 2 * B;
    }
  }
  if (V > 0) {
    auto it = image_token_in->forward(image_tokens(torch::cat({in.start_image, in.goal_image}, 0)));  // (2B, T, D)
    const int64_t T = it.size(1);
    it = (it + image_position.unsqueeze(0)).view({2, B, T, D}) + image_type.view({2, 1, 1, D});
    auto seq = it.permute({1, 0, 2, 3}).reshape({B, 2 * T, D});
    auto pad = (in.image_valid <= 0).unsqueeze(1).expand({B, 2 * T});
    if (R != B) {
      // every per-hand sequence sees both images
      seq = seq.repeat_interleave(2, 0);
      pad = pad.repeat_interleave(2, 0);
    }
    body.push_back(seq);
    body_pad.push_back(pad);
  }
  std::vector<torch::Tensor> parts;
  if (P > 0) parts.push_back(queries.unsqueeze(0).expand({R, P, D}));
  if (V > 0) parts.push_back(visual_queries.unsqueeze(0).expand({R, V, D}));
  int64_t prefix = P + V;
  if (language) {
    auto l = language->forward(in.language.remainder(config.language_buckets));
    if (R != B) l = l.repeat_interleave(2, 0);
    parts.push_back(l.unsqueeze(1));
    ++prefix;
  }
  parts.insert(parts.end(), body.begin(), body.end());
  body_pad.insert(body_pad.begin(), torch::zeros({R, prefix}, bool_opts));
  const auto x = torch::cat(parts, 1).transpose(0, 1);  // (S, R, D)
  // the transformer runs in float32 under any autocast: its sequences are a few dozen
  // tokens (little to gain), and libtorch 1.13's attention has no bfloat16 masking
  torch::Tensor y;
  {
    Float32Region fp32;
    y = transformer->forward(x.to(torch::kFloat), /*src_mask=*/{}, torch::cat(body_pad, 1));
  }
  Latents z;
  if (P > 0) z.geometric = to_code->forward(y.slice(0, 0, P).transpose(0, 1)).reshape({B, groups, P, config.code_dim});
  if (V > 0) {
    auto zv = to_visual_code->forward(y.slice(0, P, P + V).transpose(0, 1));  // (R, V, Dv)
    if (R != B) zv = zv.view({B, 2, V, config.visual.code_dim}).mean(1);      // the two hands' sequences agree on one
    z.visual = zv;
  }
  return z;
}

LamInputs LamImpl::with_directions(const LamInputs& in) const {
  const bool bidir = config.bidirectional;
  const auto both = [&](const torch::Tensor& a, const torch::Tensor& b) {
    return !a.defined() ? a : bidir ? torch::cat({a, b}, 0) : a;
  };
  // both directions in one batch: rows [0, B) forward, [B, 2B) backward (Eq. 5)
  LamInputs x;
  x.start = both(in.start, in.goal);
  x.goal = both(in.goal, in.start);
  x.valid = both(in.valid, in.valid);
  x.language = both(in.language, in.language);
  if (config.visual.enabled) {
    x.start_image = both(in.start_image, in.goal_image);
    x.goal_image = both(in.goal_image, in.start_image);
    x.image_valid = both(in.image_valid, in.image_valid);
  }
  return x;
}

torch::Tensor merge_rows(const std::vector<torch::Tensor>& parts, int64_t directions) {
  if (parts.size() == 1) return parts[0];
  std::vector<torch::Tensor> views;
  for (const auto& p : parts) views.push_back(p.view({directions, -1, p.size(-1)}));
  const auto merged = torch::cat(views, 1);
  return merged.reshape({-1, merged.size(-1)});
}

void LamImpl::apply_codebook_updates() {
  if (quantizer) quantizer->apply_update();
  if (visual_quantizer) visual_quantizer->apply_update();
}

void LamImpl::initialise_codebooks(const std::vector<LamInputs>& parts,
                                   const std::function<torch::Tensor(const torch::Tensor&)>& across_ranks) {
  const bool geometric = quantizer && quantizer->initialised.item<int64_t>() == 0;
  const bool image = visual_quantizer && visual_quantizer->initialised.item<int64_t>() == 0;
  if (!geometric && !image) return;
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> zg, zv;
  for (const LamInputs& p : parts) {
    const auto z = encode(with_directions(p));
    if (geometric) zg.push_back(z.geometric.reshape({-1, config.code_dim}));
    if (image) zv.push_back(z.visual.reshape({-1, config.visual.code_dim}));
  }
  const int64_t directions = config.bidirectional ? 2 : 1;
  const auto all = [&](const torch::Tensor& rows) { return across_ranks ? across_ranks(rows) : rows; };
  if (geometric) quantizer->initialise(all(merge_rows(zg, directions)));
  if (image) visual_quantizer->initialise(all(merge_rows(zv, directions)));
}

LamOutput LamImpl::forward(const LamInputs& in, bool train) {
  const int64_t B = in.valid.size(0);
  const bool bidir = config.bidirectional;
  const LamInputs x = with_directions(in);
  const int64_t Rb = x.valid.size(0);
  const double directions = bidir ? 2.0 : 1.0;
  const auto z = encode(x);
  const auto zero = torch::zeros({}, x.valid.options());
  LamOutput out;
  out.total = zero;
  out.rec_forward = out.rec_backward = out.commitment = zero;
  out.image_rec_forward = out.image_rec_backward = out.visual_commitment = out.visual_codebook_loss = zero;
  if (config.point_clouds) {
    const int64_t N = x.start.size(2);
    const auto vq = quantizer->forward(z.geometric, train);
    const int64_t flat = int64_t(config.latent_tokens) * config.code_dim;
    auto q = vq.quantized.reshape({Rb, groups, flat});
    // Eq. 2: one latent decoded against each hand's start cloud (UEMR), or each hand's own
    const auto latent = groups == 1 ? q.expand({Rb, 2, flat}) : q;
    const auto pred = decoder->forward(x.start.reshape({Rb * 2, N, 3}), latent.reshape({Rb * 2, flat}));
    // every point of a valid branch is valid: the unmasked Chamfer (hand masks below) saves
    // two (N × N) temporaries per cloud over masked_chamfer
    const auto target = x.goal.reshape({Rb * 2, N, 3});
    Float32Region fp32;  // the Chamfer distance in float32 under any autocast
    const auto pred32 = pred.to(torch::kFloat);
    const auto d = (pred32.pow(2).sum(-1).unsqueeze(2) + target.pow(2).sum(-1).unsqueeze(1) -
                    2 * torch::bmm(pred32, target.transpose(1, 2)))
                       .clamp_min(0);
    const auto cd = (d.amin(2).mean(1) + d.amin(1).mean(1)).view({Rb, 2});
    const auto rows = (cd * x.valid).sum(1);  // Eq. 3
    out.rec_forward = rows.slice(0, 0, B).mean();
    if (bidir) out.rec_backward = rows.slice(0, B).mean();
    out.commitment = vq.commitment;
    const double lambda = config.lambda_geometric;
    out.total = lambda * (out.rec_forward + out.rec_backward) + config.commitment * lambda * directions * vq.commitment;
    out.codes = vq.codes.reshape({Rb, groups, config.latent_tokens}).slice(0, 0, B);
    out.z_flat = z.geometric.detach().reshape({-1, config.code_dim});
  }
  if (visual()) {
    const VisualConfig& v = config.visual;
    const auto vq = visual_quantizer->forward(z.visual, train);
    const auto pred =
        image_decoder->forward(x.start_image, vq.quantized.reshape({Rb, int64_t(v.latent_tokens) * v.code_dim}));
    Float32Region fp32;
    const auto rows = (pred.to(torch::kFloat) - x.goal_image).pow(2).mean({1, 2, 3}) * x.image_valid;  // L_I-rec per pair
    out.image_rec_forward = rows.slice(0, 0, B).mean();
    if (bidir) out.image_rec_backward = rows.slice(0, B).mean();
    out.visual_commitment = vq.commitment;
    out.visual_codebook_loss = vq.codebook_loss;
    // Eq. 5 per direction: L_I-rec + L_I-codebook + β L_I-commit (the VQ terms are means
    // over both directions' rows, hence the factor)
    out.total = out.total + out.image_rec_forward + out.image_rec_backward +
                directions * (vq.codebook_loss + config.commitment * vq.commitment);
    out.visual_codes = vq.codes.slice(0, 0, B);
    out.visual_z_flat = z.visual.detach().reshape({-1, v.code_dim});
  }
  return out;
}

LamImpl::Codes LamImpl::codes(const LamInputs& in) {
  torch::NoGradGuard no_grad;
  const auto z = encode(in);
  Codes c;
  if (z.geometric.defined()) c.geometric = quantizer->forward(z.geometric, false).codes;
  if (z.visual.defined()) c.visual = visual_quantizer->forward(z.visual, false).codes;
  return c;
}

}  // namespace detail

void write_example_torchscript_encoder(const std::string& path, int tokens) {
  // a parameter-free stand-in for a frozen pretrained encoder: the first `tokens` points
  // and their squared norms as (B, T, 4) tokens
  torch::jit::Module m("ExampleEncoder");
  m.define(
      "def forward(self, x):\n"
      "    t = x[:, :" +
      std::to_string(tokens) +
      ", :]\n"
      "    return torch.cat([t, (t * t).sum(-1, keepdim=True)], -1)\n");
  m.save(path);
}

void write_example_torchscript_image_encoder(const std::string& path) {
  torch::jit::Module m("ExampleImageEncoder");
  m.define(
      "def forward(self, x):\n"
      "    b = x.size(0)\n"
      "    s = x.size(2) // 8\n"
      "    t = x.reshape([b, 3, s, 8, s, 8]).mean([3, 5])\n"
      "    return t.flatten(2).transpose(1, 2)\n");
  m.save(path);
}

void tune_allocator_for_training() {
  // keep freed blocks of the per-step (N × N) distance tensors in the heap instead of
  // returning them to the kernel: page faults otherwise cost a third of a step
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

std::vector<double> torch_masked_chamfer(const float* a, const uint8_t* am, const float* b, const uint8_t* bm,
                                         int batch, int n, int m) {
  const auto ta = torch::from_blob(const_cast<float*>(a), {batch, n, 3}).clone();
  const auto tb = torch::from_blob(const_cast<float*>(b), {batch, m, 3}).clone();
  const auto tam = torch::from_blob(const_cast<uint8_t*>(am), {batch, n}, torch::kUInt8).to(torch::kFloat);
  const auto tbm = torch::from_blob(const_cast<uint8_t*>(bm), {batch, m}, torch::kUInt8).to(torch::kFloat);
  const auto r = detail::masked_chamfer(ta, (tam > 0).to(torch::kFloat), tb, (tbm > 0).to(torch::kFloat))
                     .to(torch::kDouble)
                     .contiguous();
  return std::vector<double>(r.data_ptr<double>(), r.data_ptr<double>() + batch);
}

VqStepResult vq_step(const VqState& before, const std::vector<float>& z, double decay, double epsilon, bool update,
                     bool ema, int micro_batches) {
  detail::VectorQuantizer vq(before.codes, before.dim, decay, epsilon, ema);
  const auto copy = [](const std::vector<float>& v, std::initializer_list<int64_t> shape) {
    return torch::from_blob(const_cast<float*>(v.data()), shape).clone();
  };
  {
    torch::NoGradGuard no_grad;
    vq->codebook.copy_(copy(before.codebook, {before.codes, before.dim}));
    vq->ema_count.copy_(copy(before.ema_count, {before.codes}));
    vq->ema_sum.copy_(copy(before.ema_sum, {before.codes, before.dim}));
    vq->initialised.fill_(1);
  }
  const int64_t n = int64_t(z.size()) / before.dim;
  if (micro_batches < 1 || n % micro_batches != 0)
    throw std::invalid_argument("vq_step: " + std::to_string(n) + " vectors do not split into " +
                                std::to_string(micro_batches) + " micro-batches");
  const auto all = copy(z, {n, before.dim});
  // the trainer's accumulation: every part sees the codebook from before, the EMA step
  // comes once from all parts' statistics; losses are means of the parts' means
  std::vector<torch::Tensor> codes, quantized;
  torch::Tensor commitment, codebook_loss;
  for (int64_t j = 0; j < micro_batches; ++j) {
    const auto out = vq->forward(all.chunk(micro_batches, 0)[size_t(j)], update);
    codes.push_back(out.codes);
    quantized.push_back(out.quantized.detach());
    const auto scaled_commit = out.commitment / double(micro_batches);
    const auto scaled_book = out.codebook_loss / double(micro_batches);
    commitment = commitment.defined() ? commitment + scaled_commit : scaled_commit;
    codebook_loss = codebook_loss.defined() ? codebook_loss + scaled_book : scaled_book;
  }
  vq->apply_update();
  VqStepResult r;
  const auto c = torch::cat(codes).contiguous();
  r.codes.assign(c.data_ptr<int64_t>(), c.data_ptr<int64_t>() + n);
  const auto q = torch::cat(quantized).contiguous();
  r.quantized.assign(q.data_ptr<float>(), q.data_ptr<float>() + q.numel());
  r.commitment = commitment.item<double>();
  r.codebook_loss = codebook_loss.item<double>();
  if (!ema) {
    codebook_loss.backward();
    const auto g = vq->codebook.grad().contiguous();
    r.codebook_grad.assign(g.data_ptr<float>(), g.data_ptr<float>() + g.numel());
  }
  const auto to_vec = [](const torch::Tensor& t) {
    const auto c = t.detach().contiguous();
    return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  };
  r.after = {before.codes, before.dim, to_vec(vq->codebook), to_vec(vq->ema_count), to_vec(vq->ema_sum)};
  return r;
}

}  // namespace gala::train
