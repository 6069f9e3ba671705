// The trainer's torch ops against independent calculations: masked Chamfer vs the
// geometry module's brute force, one EMA-VQ step vs a hand computation.
#include "train/ops.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/rng.h"
#include "geometry/chamfer.h"

namespace gala::train {
namespace {

TEST(TorchChamferTest, MatchesGeometryChamferWithMasks) {
  Rng rng(7, "chamfer", -1, -1, Purpose::kSynthetic);
  const int batch = 4, n = 50, m = 37;
  std::vector<float> a(size_t(batch) * n * 3), b(size_t(batch) * m * 3);
  std::vector<uint8_t> am(size_t(batch) * n), bm(size_t(batch) * m);
  for (auto& x : a) x = float(rng.uniform(-1, 1));
  for (auto& x : b) x = float(rng.uniform(-1, 1));
  for (auto& x : am) x = rng.uniform() < 0.7;
  for (auto& x : bm) x = rng.uniform() < 0.6;
  // row 3: nothing valid in b → 0 by definition
  std::fill(bm.begin() + 3 * m, bm.end(), 0);
  am[0] = 1;
  bm[0] = 1;
  const auto got = torch_masked_chamfer(a.data(), am.data(), b.data(), bm.data(), batch, n, m);
  ASSERT_EQ(got.size(), size_t(batch));
  for (int r = 0; r < 3; ++r) {
    const geometry::PointsMap pa(a.data() + size_t(r) * n * 3, n, 3), pb(b.data() + size_t(r) * m * 3, m, 3);
    const auto want = value_or_throw(geometry::chamfer_distance(pa, std::span(am).subspan(size_t(r) * n, size_t(n)), pb,
                                                                std::span(bm).subspan(size_t(r) * m, size_t(m))));
    EXPECT_NEAR(got[size_t(r)], want.total(), 1e-5 * want.total()) << "row " << r;
  }
  EXPECT_EQ(got[3], 0.0);
}

TEST(TorchChamferTest, IdenticalCloudsGiveZero) {
  std::vector<float> a = {0, 0, 0, 1, 0, 0, 0, 1, 0};
  std::vector<uint8_t> mask = {1, 1, 1};
  EXPECT_NEAR(torch_masked_chamfer(a.data(), mask.data(), a.data(), mask.data(), 1, 3, 3)[0], 0.0, 1e-7);
}

TEST(EmaVqTest, CodeChoiceAndUpdateMatchHandComputation) {
  VqState s;
  s.codes = 2;
  s.dim = 2;
  s.codebook = {0.0f, 0.1f, 1.0f, 1.0f};
  s.ema_count = {1.0f, 1.0f};
  s.ema_sum = s.codebook;
  const std::vector<float> z = {0.0f, 0.0f, 1.0f, 1.0f, 0.9f, 1.1f};
  const double decay = 0.5, eps = 0.1;
  const VqStepResult r = vq_step(s, z, decay, eps, true);
  // nearest codes: (0,0) → e0, (1,1) → e1, (0.9,1.1) → e1
  EXPECT_EQ(r.codes, (std::vector<int64_t>{0, 1, 1}));
  // quantised vectors come from the codebook before the update
  EXPECT_EQ(r.quantized, (std::vector<float>{0.0f, 0.1f, 1.0f, 1.0f, 1.0f, 1.0f}));
  // commitment: (0.01 + 0 + 0.02) / 6 elements
  EXPECT_NEAR(r.commitment, 0.005, 1e-7);
  // EMA: count_k ← γ count_k + (1 − γ) n_k; sum_k ← γ sum_k + (1 − γ) Σ z
  const double c0 = 0.5 * 1 + 0.5 * 1, c1 = 0.5 * 1 + 0.5 * 2;
  EXPECT_NEAR(r.after.ema_count[0], c0, 1e-6);
  EXPECT_NEAR(r.after.ema_count[1], c1, 1e-6);
  const double s0[2] = {0.5 * 0.0 + 0.5 * 0.0, 0.5 * 0.1 + 0.5 * 0.0};
  const double s1[2] = {0.5 * 1.0 + 0.5 * 1.9, 0.5 * 1.0 + 0.5 * 2.1};
  EXPECT_NEAR(r.after.ema_sum[1], s0[1], 1e-6);
  EXPECT_NEAR(r.after.ema_sum[2], s1[0], 1e-6);
  // Laplace smoothing: n = Σ count, ĉ_k = (c_k + ε) / (n + K ε) · n; e_k = sum_k / ĉ_k
  const double n = c0 + c1;
  const double h0 = (c0 + eps) / (n + 2 * eps) * n, h1 = (c1 + eps) / (n + 2 * eps) * n;
  EXPECT_NEAR(r.after.codebook[0], s0[0] / h0, 1e-6);
  EXPECT_NEAR(r.after.codebook[1], s0[1] / h0, 1e-6);
  EXPECT_NEAR(r.after.codebook[2], s1[0] / h1, 1e-6);
  EXPECT_NEAR(r.after.codebook[3], s1[1] / h1, 1e-6);
}

TEST(EmaVqTest, NoUpdateLeavesTheCodebook) {
  VqState s{3, 1, {0.0f, 1.0f, 2.0f}, {1.0f, 1.0f, 1.0f}, {0.0f, 1.0f, 2.0f}};
  const VqStepResult r = vq_step(s, {1.4f, 1.6f, -3.0f}, 0.9, 1e-5, false);
  EXPECT_EQ(r.codes, (std::vector<int64_t>{1, 2, 0}));
  EXPECT_EQ(r.after.codebook, s.codebook);
  EXPECT_EQ(r.after.ema_count, s.ema_count);
}

TEST(LearnedVqTest, CodebookLossAndGradientMatchHandComputation) {
  // the visual branch's codebook: a parameter moved by ||sg(z) − e||², not by EMA
  VqState s{2, 2, {0.0f, 0.1f, 1.0f, 1.0f}, {1.0f, 1.0f}, {0.0f, 0.1f, 1.0f, 1.0f}};
  const std::vector<float> z = {0.0f, 0.0f, 1.0f, 1.0f, 0.9f, 1.1f};
  const VqStepResult r = vq_step(s, z, 0.5, 0.1, /*update=*/true, /*ema=*/false);
  EXPECT_EQ(r.codes, (std::vector<int64_t>{0, 1, 1}));
  // codebook loss and commitment have the same value: (0.01 + 0 + 0.02) / 6 elements
  EXPECT_NEAR(r.codebook_loss, 0.005, 1e-7);
  EXPECT_NEAR(r.commitment, 0.005, 1e-7);
  // d/de_k of (1 / (n·D)) Σ_{i → k} ||z_i − e_k||² = −(2 / (n·D)) Σ_{i → k} (z_i − e_k), n·D = 6
  ASSERT_EQ(r.codebook_grad.size(), 4u);
  EXPECT_NEAR(r.codebook_grad[0], -(2.0 / 6) * (0.0 - 0.0), 1e-7);
  EXPECT_NEAR(r.codebook_grad[1], -(2.0 / 6) * (0.0 - 0.1), 1e-7);
  EXPECT_NEAR(r.codebook_grad[2], -(2.0 / 6) * ((1.0 - 1.0) + (0.9 - 1.0)), 1e-7);
  EXPECT_NEAR(r.codebook_grad[3], -(2.0 / 6) * ((1.0 - 1.0) + (1.1 - 1.0)), 1e-7);
  // no EMA move of the vectors; usage counts still decay towards the assignments
  EXPECT_EQ(r.after.codebook, s.codebook);
  EXPECT_NEAR(r.after.ema_count[0], 0.5 * 1 + 0.5 * 1, 1e-6);
  EXPECT_NEAR(r.after.ema_count[1], 0.5 * 1 + 0.5 * 2, 1e-6);
}

}  // namespace
}  // namespace gala::train
