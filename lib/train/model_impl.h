// Internal: the libtorch modules of the reference latent-action model. Only model.cpp
// and trainer.cpp include this (it pulls in <torch/torch.h>); public headers stay torch-free.
#pragma once

#include <torch/script.h>
#include <torch/torch.h>

#include <cstdint>
#include <optional>

#include "train/config.h"

namespace gala::train::detail {

/// Masked symmetric Chamfer distance per batch row, squared Euclidean: a (B,N,3) with
/// point mask am (B,N), b (B,M,3) with bm (B,M) (1 valid, 0 not). Rows without a valid
/// point on either side give 0.
torch::Tensor masked_chamfer(const torch::Tensor& a, const torch::Tensor& am, const torch::Tensor& b,
                             const torch::Tensor& bm);

/// PointNet with local grouping: strided centroids, k nearest neighbours, a shared MLP on
/// centroid-relative coordinates, max-pooled per group, plus a centroid position embedding.
struct PointEncoderImpl : torch::nn::Module {
  PointEncoderImpl(const ModelConfig& c, int num_points);
  /// (B, N, 3) → (B, M, C) cloud tokens.
  torch::Tensor forward(const torch::Tensor& points);
  int centroids, neighbours, num_points;
  torch::Tensor centroid_index;  // (M) strided indices
  torch::nn::Sequential local{nullptr};
  torch::nn::Linear position{nullptr};
};
TORCH_MODULE(PointEncoder);

/// EMA vector quantiser (Eq. 1): nearest code, codebook updated by exponential moving
/// averages of assigned counts and sums with Laplace smoothing, straight-through gradient.
struct VectorQuantizerImpl : torch::nn::Module {
  VectorQuantizerImpl(int codes, int dim, double decay, double epsilon);
  struct Output {
    torch::Tensor quantized;   ///< straight-through: z + sg(q − z)
    torch::Tensor codes;       ///< int64, shape of z without the last axis
    torch::Tensor commitment;  ///< mean ||z − sg(q)||²
  };
  /// `update`: apply the EMA update from this batch (training).
  Output forward(const torch::Tensor& z, bool update);
  /// Replaces codes whose EMA count is below `threshold` by rows of `z_flat` (N, D)
  /// chosen with gala::Rng(key); returns how many were restarted.
  int restart_dead(const torch::Tensor& z_flat, double threshold, uint64_t key);
  int codes, dim;
  double decay, epsilon;
  uint64_t init_key = 0;  ///< key of the first-batch initialisation draw
  torch::Tensor codebook, ema_count, ema_sum, initialised;
};
TORCH_MODULE(VectorQuantizer);

/// D_G(P_s, Q(Z)): per-point features of the start cloud, their max-pooled summary and the
/// flattened quantised latent → per-point offsets; P̂_g = P_s + offset.
struct DecoderImpl : torch::nn::Module {
  DecoderImpl(const ModelConfig& c);
  torch::Tensor forward(const torch::Tensor& start, const torch::Tensor& latent);
  torch::nn::Sequential point{nullptr}, head{nullptr};
  torch::nn::Linear condition{nullptr};
};
TORCH_MODULE(Decoder);

/// Losses and codes of one batch.
struct LamOutput {
  torch::Tensor total;
  torch::Tensor rec_forward, rec_backward, commitment;  // scalars (rec_backward 0 when off)
  torch::Tensor codes;   ///< forward codes (B, G, N_p), G = 1 with UEMR, 2 without
  torch::Tensor z_flat;  ///< detached encoder outputs of the batch (for restarts)
};

/// The latent-action model: shared point encoder, spatiotemporal transformer over start
/// and goal tokens of both hands (+ optional language token) → N_p latent tokens, shared
/// EMA-VQ codebook, shared decoder, bidirectional masked-Chamfer objective (Eq. 2–6).
struct LamImpl : torch::nn::Module {
  LamImpl(const ModelConfig& c, int num_points, uint64_t seed);
  /// start, goal (B, 2, N, 3); valid (B, 2) float; language (B) int64 bucket → z (B, G, N_p, D).
  torch::Tensor encode(const torch::Tensor& start, const torch::Tensor& goal, const torch::Tensor& valid,
                       const torch::Tensor& language);
  /// Full objective; `train` updates the codebook EMA.
  LamOutput forward(const torch::Tensor& start, const torch::Tensor& goal, const torch::Tensor& valid,
                    const torch::Tensor& language, bool train);
  /// Codes only, forward direction, no update: (B, G, N_p).
  torch::Tensor codes(const torch::Tensor& start, const torch::Tensor& goal, const torch::Tensor& valid,
                      const torch::Tensor& language);
  /// Cloud tokens of (B, N, 3) clouds: the built-in encoder or the frozen TorchScript one.
  torch::Tensor cloud_tokens(const torch::Tensor& clouds);

  ModelConfig config;
  int num_points;
  int groups;  // G
  PointEncoder encoder{nullptr};
  std::optional<torch::jit::Module> scripted;
  torch::nn::Linear token_in{nullptr};
  torch::Tensor type_embedding;  // (4, dim): start L, start R, goal L, goal R
  torch::Tensor queries;         // (N_p, dim)
  torch::nn::Embedding language{nullptr};
  torch::nn::TransformerEncoder transformer{nullptr};
  torch::nn::Linear to_code{nullptr};
  VectorQuantizer quantizer{nullptr};
  Decoder decoder{nullptr};
};
TORCH_MODULE(Lam);

}  // namespace gala::train::detail
