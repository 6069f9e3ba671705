// Torch-free entry points to the model's building blocks, for tests that check them
// against independent calculations (masked Chamfer, one EMA-VQ step).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace gala::train {

/// The trainer's masked squared Chamfer distance, per batch row: a (batch, n, 3) with
/// point mask am (batch, n), b (batch, m, 3) with mask bm (batch, m); non-zero = valid.
std::vector<double> torch_masked_chamfer(const float* a, const uint8_t* am, const float* b, const uint8_t* bm,
                                         int batch, int n, int m);

/// State of an EMA codebook: codes × dim row-major arrays.
struct VqState {
  int codes = 0, dim = 0;
  std::vector<float> codebook, ema_count, ema_sum;
};

struct VqStepResult {
  std::vector<int64_t> codes;        ///< chosen code per input vector
  std::vector<float> quantized;      ///< the chosen codes' vectors (pre-update codebook)
  double commitment = 0;             ///< mean over vectors and dimensions of (z − q)²
  double codebook_loss = 0;          ///< learned codebook: the same mean, gradient to the codes (0 with EMA)
  std::vector<float> codebook_grad;  ///< learned codebook: d codebook_loss / d codebook (codes × dim)
  VqState after;
};

/// One training step of the trainer's VectorQuantizer over `z` (n × dim) (the
/// data-dependent first-batch initialisation is skipped). `ema` true: the geometric
/// branch's EMA codebook, updated when `update`; false: the visual branch's learned
/// codebook, whose codebook-loss gradient is returned (ema_count still tracks usage when
/// `update`). `micro_batches` > 1 splits z into that many consecutive equal parts fed
/// one after the other as under train.grad_accumulation (one EMA step from all parts'
/// statistics, losses the mean of the parts'); n must be a multiple of it, else
/// std::invalid_argument.
VqStepResult vq_step(const VqState& before, const std::vector<float>& z, double decay, double epsilon, bool update,
                     bool ema = true, int micro_batches = 1);

/// Writes a parameter-free TorchScript encoder, (B, N, 3) → (B, tokens, 4): the first
/// `tokens` points with their squared norms. It shows (and tests) the module contract
/// of model.encoder.torchscript; a real one would be a frozen pretrained network.
void write_example_torchscript_encoder(const std::string& path, int tokens);

/// Writes a parameter-free TorchScript image encoder, (B, 3, S, S) RGB in [0, 1] →
/// (B, (S/8)², 3): the mean colour of each 8 × 8 block in raster order. It shows (and
/// tests) the module contract of model.visual.torchscript, e.g. a frozen DINOv2 export.
void write_example_torchscript_image_encoder(const std::string& path);

}  // namespace gala::train
