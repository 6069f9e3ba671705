// Internal: the libtorch modules of the reference latent-action model. Only model.cpp
// and trainer.cpp include this (it pulls in <torch/torch.h>); public headers stay torch-free.
#pragma once

#include <ATen/autocast_mode.h>
#include <torch/script.h>
#include <torch/torch.h>
#include <torch/version.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "train/config.h"

namespace gala::train::detail {

/// Float32 inside the scope whatever autocast outside says (torch.autocast(enabled=False)):
/// for the distances the model ranks or minimises, whose |a|² + |b|² − 2 a·b form loses
/// every digit in bfloat16. Inputs must be cast to float inside.
struct Float32Region {
  c10::impl::ExcludeDispatchKeyGuard guard{
      c10::DispatchKeySet({c10::DispatchKey::AutocastCPU, c10::DispatchKey::AutocastCUDA})};
};

/// train.precision "bf16": bfloat16 autocast on `device`'s type for the scope (forward
/// passes only; backward runs outside it, as torch recommends); "fp32": nothing.
class AutocastScope {
 public:
  AutocastScope(const std::string& precision, const torch::Device& device);
  ~AutocastScope();
  AutocastScope(const AutocastScope&) = delete;
  AutocastScope& operator=(const AutocastScope&) = delete;

 private:
  bool active_ = false;
  bool was_enabled_ = false;
  c10::DeviceType type_ = c10::DeviceType::CPU;
  at::ScalarType was_dtype_ = at::kFloat;
};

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

/// Vector quantiser (Eq. 1): nearest code, straight-through gradient. With `ema` (the
/// geometric branch) the codebook is a buffer updated by exponential moving averages of
/// assigned counts and sums with Laplace smoothing; without it (the visual branch, "the
/// conventional VQ manner") the codebook is a parameter trained by the codebook loss
/// ||sg(z) − e||². Either way ema_count tracks code usage for dead-code restarts.
///
/// The EMA update is two-phase so that gradient accumulation can feed it several
/// micro-batches: forward(z, true) adds the batch's assignment counts and sums to
/// pending statistics (the codebook stays as it was), apply_update() then takes one EMA
/// step with their totals. K micro-batches followed by one apply_update() give the
/// update of the one batch they form (up to float rounding of the sums).
struct VectorQuantizerImpl : torch::nn::Module {
  VectorQuantizerImpl(int codes, int dim, double decay, double epsilon, bool ema = true);
  struct Output {
    torch::Tensor quantized;      ///< straight-through: z + sg(q − z)
    torch::Tensor codes;          ///< int64, shape of z without the last axis
    torch::Tensor commitment;     ///< mean ||z − sg(q)||²
    torch::Tensor codebook_loss;  ///< mean ||sg(z) − q||² (0 with EMA updates)
  };
  /// `update` (training): add this batch's counts and sums to the pending statistics;
  /// an uninitialised codebook is first initialised from this batch (initialise()).
  Output forward(const torch::Tensor& z, bool update);
  /// One EMA step from the pending statistics, which it clears: count ← γ count +
  /// (1 − γ) Σ n_k, sum ← γ sum + (1 − γ) Σ z (learned codebook: count only). No-op
  /// without pending statistics.
  void apply_update();
  /// The data-dependent start: every code becomes a row of `z_flat` (N, D) drawn with
  /// gala::Rng(init_key); marks the codebook initialised.
  void initialise(const torch::Tensor& z_flat);
  /// Replaces codes whose EMA count is below `threshold` by rows of `z_flat` (N, D)
  /// chosen with gala::Rng(key); returns how many were restarted.
  int restart_dead(const torch::Tensor& z_flat, double threshold, uint64_t key);
  int codes, dim;
  double decay, epsilon;
  bool ema;
  uint64_t init_key = 0;  ///< key of the first-batch initialisation draw
  torch::Tensor codebook, ema_count, ema_sum, initialised;
  /// Σ assignments (codes) and Σ assigned z (codes × dim) since the last apply_update();
  /// not module buffers (never in a checkpoint, which is written between steps);
  /// undefined when nothing is pending.
  torch::Tensor pending_count, pending_sum;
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

/// The image encoder trained from scratch: three stride-2 4×4 convolutions,
/// (B, 3, S, S) RGB in [0, 1] → (B, (S/8)², 2·width) tokens in raster order.
struct ImageEncoderImpl : torch::nn::Module {
  ImageEncoderImpl(const VisualConfig& c);
  torch::Tensor forward(const torch::Tensor& images);
  torch::nn::Sequential net{nullptr};
};
TORCH_MODULE(ImageEncoder);

/// D_I(I_s, Q(Z_I)): a small U-Net over the start image whose bottleneck receives the
/// flattened quantised visual latent; Î_g = I_s + predicted change.
struct ImageDecoderImpl : torch::nn::Module {
  ImageDecoderImpl(const VisualConfig& c);
  torch::Tensor forward(const torch::Tensor& start, const torch::Tensor& latent);
  torch::nn::Sequential down1{nullptr}, down2{nullptr}, down3{nullptr};
  torch::nn::Sequential up3{nullptr}, up2{nullptr};
  torch::nn::ConvTranspose2d up1{nullptr};
  torch::nn::Linear condition{nullptr};
};
TORCH_MODULE(ImageDecoder);

/// One batch on the model's device: start, goal (B, 2, N, 3); valid (B, 2) float;
/// language (B) int64 bucket; with images start_image, goal_image (B, 3, S, S) RGB in
/// [0, 1] and image_valid (B) float (undefined tensors without).
struct LamInputs {
  torch::Tensor start, goal, valid, language;
  torch::Tensor start_image, goal_image, image_valid;
};

/// Encoder outputs before quantisation (undefined for a branch that is off).
struct Latents {
  torch::Tensor geometric;  ///< (B, G, N_p, D_G)
  torch::Tensor visual;     ///< (B, N_I, D_I)
};

/// Losses and codes of one batch; scalars of a branch that is off are 0, its tensors undefined.
struct LamOutput {
  torch::Tensor total;
  torch::Tensor rec_forward, rec_backward, commitment;  // scalars (rec_backward 0 when off)
  torch::Tensor codes;                                  ///< forward codes (B, G, N_p), G = 1 with UEMR, 2 without
  torch::Tensor z_flat;                                 ///< detached encoder outputs of the batch (for restarts)
  // visual branch (Eq. 5's L_I terms)
  torch::Tensor image_rec_forward, image_rec_backward;  ///< mean squared pixel error, [0, 1] units
  torch::Tensor visual_commitment, visual_codebook_loss;
  torch::Tensor visual_codes;  ///< forward codes (B, N_I)
  torch::Tensor visual_z_flat;
};

/// Rows of per-micro-batch encoder outputs (each (directions · b · T, D): the forward
/// rows of its b pairs, then the backward ones) in the order one batch of all the pairs
/// would have them: every part's forward rows, then every part's backward rows.
torch::Tensor merge_rows(const std::vector<torch::Tensor>& parts, int64_t directions);

/// The latent-action model: shared point encoder, spatiotemporal transformer over start
/// and goal tokens of both hands (+ optional image and language tokens) → N_p geometric
/// latent tokens (+ N_I visual ones), shared EMA-VQ codebook, shared decoder,
/// bidirectional masked-Chamfer objective (Eq. 2–6), and the optional visual branch.
struct LamImpl : torch::nn::Module {
  /// `image_size`: side of the input images (0 without the visual branch).
  LamImpl(const ModelConfig& c, int num_points, int image_size, uint64_t seed);
  Latents encode(const LamInputs& in);
  /// Full objective; `train` adds the batch's codebook statistics to the quantisers'
  /// pending ones (apply_codebook_updates() commits them) and initialises uninitialised
  /// codebooks from this batch.
  LamOutput forward(const LamInputs& in, bool train);
  /// One EMA step of each codebook from the statistics of the forward passes since the last call.
  void apply_codebook_updates();
  /// Initialises the codebooks (if not yet) from the encoder outputs of `parts`, the
  /// micro-batches of one step in order, merged into the row order of the one batch
  /// they form (merge_rows()); no gradient. In a data-parallel run `across_ranks` maps
  /// this rank's merged rows to those of the whole step (every rank's, merged again), so
  /// every rank draws the same codes from the same rows as one process would.
  void initialise_codebooks(const std::vector<LamInputs>& parts,
                            const std::function<torch::Tensor(const torch::Tensor&)>& across_ranks = {});
  /// `in` with the reversed pairs appended (rows [0, B) forward, [B, 2B) backward) when
  /// bidirectional, else `in`.
  LamInputs with_directions(const LamInputs& in) const;
  /// Codes only, forward direction, no update: geometric (B, G, N_p), visual (B, N_I).
  struct Codes {
    torch::Tensor geometric, visual;
  };
  Codes codes(const LamInputs& in);
  /// Cloud tokens of (B, N, 3) clouds: the built-in encoder or the frozen TorchScript one.
  torch::Tensor cloud_tokens(const torch::Tensor& clouds);
  /// Image tokens of (B, 3, S, S) images: the built-in CNN or the frozen TorchScript one.
  torch::Tensor image_tokens(const torch::Tensor& images);
  bool visual() const { return config.visual.enabled; }

  ModelConfig config;
  int num_points;
  int image_size;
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
  // visual branch
  ImageEncoder image_encoder{nullptr};
  std::optional<torch::jit::Module> image_scripted;
  torch::nn::Linear image_token_in{nullptr};
  torch::Tensor image_position;  // (T, dim)
  torch::Tensor image_type;      // (2, dim): start image, goal image
  torch::Tensor visual_queries;  // (N_I, dim)
  torch::nn::Linear to_visual_code{nullptr};
  VectorQuantizer visual_quantizer{nullptr};
  ImageDecoder image_decoder{nullptr};
};
TORCH_MODULE(Lam);

}  // namespace gala::train::detail
