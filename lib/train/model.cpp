// The reference latent-action model in libtorch: local-grouping PointNet encoder,
// spatiotemporal transformer, EMA-VQ codebook, start-conditioned decoder, Chamfer loss.
#include <malloc.h>

#include <cstring>

#include "core/rng.h"
#include "train/model_impl.h"
#include "train/ops.h"

namespace gala::train {
namespace detail {

torch::Tensor masked_chamfer(const torch::Tensor& a, const torch::Tensor& am, const torch::Tensor& b,
                             const torch::Tensor& bm) {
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
  local = register_module("local", torch::nn::Sequential(torch::nn::Linear(3, w), torch::nn::ReLU(),
                                                         torch::nn::Linear(w, w), torch::nn::ReLU(),
                                                         torch::nn::Linear(w, w)));
  position = register_module("position", torch::nn::Linear(3, w));
}

torch::Tensor PointEncoderImpl::forward(const torch::Tensor& p) {
  const int64_t B = p.size(0), N = p.size(1);
  const auto cent = p.index_select(1, centroid_index);  // (B, M, 3)
  const auto d = cent.pow(2).sum(-1).unsqueeze(2) + p.pow(2).sum(-1).unsqueeze(1) - 2 * torch::bmm(cent, p.transpose(1, 2));
  const auto knn = std::get<1>(d.topk(neighbours, -1, /*largest=*/false, /*sorted=*/true));  // (B, M, k)
  const auto grouped = p.gather(1, knn.reshape({B, -1, 1}).expand({B, centroids * neighbours, 3}))
                           .view({B, centroids, neighbours, 3});
  // groups are ~0.1 units across in the unit ball: scale relative offsets up to O(1)
  const auto rel = (grouped - cent.unsqueeze(2)) * 10.0;
  (void)N;
  return std::get<0>(local->forward(rel).max(2)) + position->forward(cent);
}

VectorQuantizerImpl::VectorQuantizerImpl(int k, int d, double dec, double eps)
    : codes(k), dim(d), decay(dec), epsilon(eps) {
  codebook = register_buffer("codebook", torch::randn({k, d}));
  ema_count = register_buffer("ema_count", torch::ones({k}));
  ema_sum = register_buffer("ema_sum", codebook.clone());
  initialised = register_buffer("initialised", torch::zeros({1}, torch::kLong));
}

VectorQuantizerImpl::Output VectorQuantizerImpl::forward(const torch::Tensor& z, bool update) {
  const auto flat = z.reshape({-1, dim});
  if (update && initialised.item<int64_t>() == 0) {
    // data-dependent start: every code becomes an encoder output of the first batch
    restart_dead(flat.detach(), std::numeric_limits<double>::infinity(), init_key);
    initialised.fill_(1);
  }
  const auto dist = flat.pow(2).sum(1, true) - 2 * flat.matmul(codebook.t()) + codebook.pow(2).sum(1).unsqueeze(0);
  const auto idx = dist.argmin(1);
  const auto q = codebook.index_select(0, idx);
  if (update) {
    torch::NoGradGuard no_grad;
    const auto onehot = torch::one_hot(idx, codes).to(flat.scalar_type());
    ema_count.mul_(decay).add_(onehot.sum(0), 1 - decay);
    ema_sum.mul_(decay).add_(onehot.t().matmul(flat.detach()), 1 - decay);
    const auto n = ema_count.sum();
    const auto smoothed = (ema_count + epsilon) / (n + codes * epsilon) * n;
    codebook.copy_(ema_sum / smoothed.unsqueeze(1));
  }
  Output out;
  out.commitment = (flat - q.detach()).pow(2).mean();
  out.quantized = (flat + (q - flat).detach()).view(z.sizes());
  auto shape = z.sizes().vec();
  shape.pop_back();
  out.codes = idx.view(shape);
  return out;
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
  const auto src = z_flat.index_select(0, torch::tensor(pick, torch::kLong).to(z_flat.device())).to(dev);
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

LamImpl::LamImpl(const ModelConfig& c, int n, uint64_t seed) : config(c), num_points(n), groups(c.uemr ? 1 : 2) {
  int width = c.encoder_width;
  if (!c.torchscript.empty()) {
    scripted = torch::jit::load(c.torchscript);
    scripted->eval();
    torch::NoGradGuard no_grad;
    const auto probe = scripted->forward({torch::zeros({1, n, 3})}).toTensor();
    if (probe.dim() != 3) throw std::runtime_error("torchscript encoder must return (B, T, C) tokens: " + c.torchscript);
    width = int(probe.size(2));
  } else {
    encoder = register_module("encoder", PointEncoder(c, n));
  }
  token_in = register_module("token_in", torch::nn::Linear(width, c.dim));
  type_embedding = register_parameter("type_embedding", torch::randn({4, c.dim}) * 0.02);
  queries = register_parameter("queries", torch::randn({c.latent_tokens, c.dim}) * 0.02);
  if (c.language_buckets > 0) language = register_module("language", torch::nn::Embedding(c.language_buckets, c.dim));
  transformer = register_module(
      "transformer",
      torch::nn::TransformerEncoder(torch::nn::TransformerEncoderOptions(
          torch::nn::TransformerEncoderLayerOptions(c.dim, c.heads).dim_feedforward(2 * c.dim).dropout(0.0),
          c.layers)));
  to_code = register_module("to_code", torch::nn::Linear(c.dim, c.code_dim));
  quantizer = register_module("quantizer",
                              VectorQuantizer(c.codebook_size, c.code_dim, c.ema_decay, c.ema_epsilon));
  quantizer->init_key = rng_key(seed, "codebook", -1, -1, Purpose::kModelInit);
  decoder = register_module("decoder", Decoder(c));
}

torch::Tensor LamImpl::cloud_tokens(const torch::Tensor& clouds) {
  if (scripted) {
    torch::NoGradGuard no_grad;
    return scripted->forward({clouds}).toTensor().detach();
  }
  return encoder->forward(clouds);
}

torch::Tensor LamImpl::encode(const torch::Tensor& start, const torch::Tensor& goal, const torch::Tensor& valid,
                              const torch::Tensor& lang) {
  const int64_t B = start.size(0), N = start.size(2), D = config.dim, P = config.latent_tokens;
  // cloud order: start L, start R, goal L, goal R
  const auto clouds = torch::cat({start, goal}, 1).reshape({B * 4, N, 3});
  auto tok = token_in->forward(cloud_tokens(clouds));
  const int64_t M = tok.size(1);
  tok = tok.view({B, 4, M, D}) + type_embedding.view({1, 4, 1, D});
  const auto missing = (valid <= 0);                                      // (B, 2)
  const auto pad4 = torch::cat({missing, missing}, 1).unsqueeze(2).expand({B, 4, M});  // (B, 4, M)
  torch::Tensor seq, pad;
  int64_t R = B;
  if (config.uemr) {
    seq = tok.reshape({B, 4 * M, D});
    pad = pad4.reshape({B, 4 * M});
  } else {
    // one sequence per hand: its start and goal tokens
    const auto order = torch::tensor({0, 2, 1, 3}, torch::kLong).to(tok.device());
    seq = tok.index_select(1, order).reshape({B * 2, 2 * M, D});
    pad = pad4.index_select(1, order).reshape({B * 2, 2 * M});
    R = 2 * B;
  }
  std::vector<torch::Tensor> parts = {queries.unsqueeze(0).expand({R, P, D})};
  int64_t prefix = P;
  if (language) {
    auto l = language->forward(lang.remainder(config.language_buckets));
    if (R != B) l = l.repeat_interleave(2, 0);
    parts.push_back(l.unsqueeze(1));
    ++prefix;
  }
  parts.push_back(seq);
  const auto x = torch::cat(parts, 1).transpose(0, 1);  // (S, R, D)
  const auto key_pad =
      torch::cat({torch::zeros({R, prefix}, torch::TensorOptions().dtype(torch::kBool).device(pad.device())), pad}, 1);
  const auto y = transformer->forward(x, /*src_mask=*/{}, key_pad);
  const auto z = to_code->forward(y.slice(0, 0, P).transpose(0, 1));  // (R, P, Dc)
  return z.reshape({B, groups, P, config.code_dim});
}

LamOutput LamImpl::forward(const torch::Tensor& start, const torch::Tensor& goal, const torch::Tensor& valid,
                           const torch::Tensor& lang, bool train) {
  const int64_t B = start.size(0), N = start.size(2);
  const bool bidir = config.bidirectional;
  // both directions in one batch: rows [0, B) forward, [B, 2B) backward (Eq. 5)
  const auto s_in = bidir ? torch::cat({start, goal}, 0) : start;
  const auto g_in = bidir ? torch::cat({goal, start}, 0) : goal;
  const auto v = bidir ? torch::cat({valid, valid}, 0) : valid;
  const auto l = bidir ? torch::cat({lang, lang}, 0) : lang;
  const int64_t Rb = s_in.size(0);
  const auto z = encode(s_in, g_in, v, l);  // (Rb, G, P, Dc)
  const auto vq = quantizer->forward(z, train);
  const int64_t flat = int64_t(config.latent_tokens) * config.code_dim;
  auto q = vq.quantized.reshape({Rb, groups, flat});
  // Eq. 2: one latent decoded against each hand's start cloud (UEMR), or each hand's own
  const auto latent = groups == 1 ? q.expand({Rb, 2, flat}) : q;
  const auto pred = decoder->forward(s_in.reshape({Rb * 2, N, 3}), latent.reshape({Rb * 2, flat}));
  // every point of a valid branch is valid: the unmasked Chamfer (hand masks below) saves
  // two (N × N) temporaries per cloud over masked_chamfer
  const auto target = g_in.reshape({Rb * 2, N, 3});
  const auto d = (pred.pow(2).sum(-1).unsqueeze(2) + target.pow(2).sum(-1).unsqueeze(1) -
                  2 * torch::bmm(pred, target.transpose(1, 2)))
                     .clamp_min(0);
  const auto cd = (d.amin(2).mean(1) + d.amin(1).mean(1)).view({Rb, 2});
  const auto rows = (cd * v).sum(1);  // Eq. 3
  LamOutput out;
  out.rec_forward = rows.slice(0, 0, B).mean();
  out.rec_backward = bidir ? rows.slice(0, B).mean() : torch::zeros({}, rows.options());
  out.commitment = vq.commitment;
  const double directions = bidir ? 2.0 : 1.0;
  const double lambda = config.lambda_geometric;
  out.total = lambda * (out.rec_forward + out.rec_backward) + config.commitment * lambda * directions * vq.commitment;
  out.codes = vq.codes.reshape({Rb, groups, config.latent_tokens}).slice(0, 0, B);
  out.z_flat = z.detach().reshape({-1, config.code_dim});
  return out;
}

torch::Tensor LamImpl::codes(const torch::Tensor& start, const torch::Tensor& goal, const torch::Tensor& valid,
                             const torch::Tensor& lang) {
  torch::NoGradGuard no_grad;
  return quantizer->forward(encode(start, goal, valid, lang), false).codes;
}

}  // namespace detail

void write_example_torchscript_encoder(const std::string& path, int tokens) {
  // a parameter-free stand-in for a frozen pretrained encoder: the first `tokens` points
  // and their squared norms as (B, T, 4) tokens
  torch::jit::Module m("ExampleEncoder");
  m.define("def forward(self, x):\n"
           "    t = x[:, :" + std::to_string(tokens) + ", :]\n"
           "    return torch.cat([t, (t * t).sum(-1, keepdim=True)], -1)\n");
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

VqStepResult vq_step(const VqState& before, const std::vector<float>& z, double decay, double epsilon, bool update) {
  detail::VectorQuantizer vq(before.codes, before.dim, decay, epsilon);
  const auto copy = [](const std::vector<float>& v, std::initializer_list<int64_t> shape) {
    return torch::from_blob(const_cast<float*>(v.data()), shape).clone();
  };
  vq->codebook.copy_(copy(before.codebook, {before.codes, before.dim}));
  vq->ema_count.copy_(copy(before.ema_count, {before.codes}));
  vq->ema_sum.copy_(copy(before.ema_sum, {before.codes, before.dim}));
  vq->initialised.fill_(1);
  const int64_t n = int64_t(z.size()) / before.dim;
  const auto out = vq->forward(copy(z, {n, before.dim}), update);
  VqStepResult r;
  const auto codes = out.codes.contiguous();
  r.codes.assign(codes.data_ptr<int64_t>(), codes.data_ptr<int64_t>() + n);
  const auto q = out.quantized.detach().contiguous();
  r.quantized.assign(q.data_ptr<float>(), q.data_ptr<float>() + q.numel());
  r.commitment = out.commitment.item<double>();
  const auto to_vec = [](const torch::Tensor& t) {
    const auto c = t.contiguous();
    return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  };
  r.after = {before.codes, before.dim, to_vec(vq->codebook), to_vec(vq->ema_count), to_vec(vq->ema_sum)};
  return r;
}

}  // namespace gala::train
