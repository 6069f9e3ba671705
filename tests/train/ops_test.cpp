// The trainer's torch ops against independent calculations: masked Chamfer vs the
// geometry module's brute force, one EMA-VQ step vs a hand computation, accumulated
// micro-batches vs one batch.
#include "train/ops.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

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

// train.grad_accumulation: K micro-batches with the EMA step deferred to the end give
// the update of the one batch they form; an EMA step per micro-batch would not
TEST(EmaVqTest, AccumulatedMicroBatchesGiveTheOneBatchUpdate) {
  Rng rng(11, "vq-accumulation", -1, -1, Purpose::kSynthetic);
  VqState s;
  s.codes = 8;
  s.dim = 4;
  for (int i = 0; i < s.codes * s.dim; ++i) s.codebook.push_back(float(rng.uniform(-1, 1)));
  for (int k = 0; k < s.codes; ++k) s.ema_count.push_back(float(rng.uniform(0.5, 2)));
  for (int i = 0; i < s.codes * s.dim; ++i) s.ema_sum.push_back(s.codebook[size_t(i)] * s.ema_count[size_t(i / s.dim)]);
  const int n = 64;
  std::vector<float> z;
  for (int i = 0; i < n * s.dim; ++i) z.push_back(float(rng.uniform(-1.2, 1.2)));
  const double decay = 0.8, eps = 1e-5;
  const VqStepResult one = vq_step(s, z, decay, eps, true);
  const VqStepResult four = vq_step(s, z, decay, eps, true, /*ema=*/true, /*micro_batches=*/4);
  // every micro-batch chose its codes from the codebook before the step
  EXPECT_EQ(four.codes, one.codes);
  EXPECT_EQ(four.quantized, one.quantized);
  EXPECT_NEAR(four.commitment, one.commitment, 1e-7);
  // the statistics are sums over 16-vector parts instead of one 64-vector sum: equal up
  // to float rounding of those sums
  const auto near = [](const std::vector<float>& a, const std::vector<float>& b, double tol) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
      if (std::abs(a[i] - b[i]) > tol) return false;
    return true;
  };
  EXPECT_TRUE(near(four.after.ema_count, one.after.ema_count, 1e-6));
  EXPECT_TRUE(near(four.after.ema_sum, one.after.ema_sum, 1e-6));
  EXPECT_TRUE(near(four.after.codebook, one.after.codebook, 1e-6));
  // the one-batch update by hand for one used code: count ← γ c + (1 − γ) n_k
  std::vector<int> assigned(size_t(s.codes), 0);
  for (const int64_t c : one.codes) ++assigned[size_t(c)];
  for (int k = 0; k < s.codes; ++k)
    EXPECT_NEAR(four.after.ema_count[size_t(k)], decay * s.ema_count[size_t(k)] + (1 - decay) * assigned[size_t(k)],
                1e-5)
        << "code " << k;
  // four EMA steps, one per micro-batch, decay the old statistics four times: far off
  VqState per_part = s;
  for (int j = 0; j < 4; ++j) {
    const std::vector<float> part(z.begin() + j * (n / 4) * s.dim, z.begin() + (j + 1) * (n / 4) * s.dim);
    per_part = vq_step(per_part, part, decay, eps, true).after;
  }
  EXPECT_FALSE(near(per_part.ema_count, one.after.ema_count, 1e-2));
  EXPECT_FALSE(near(per_part.codebook, one.after.codebook, 1e-2));
  // the learned codebook (visual branch): its usage counts are deferred the same way, and
  // the codebook-loss gradient is that of the batch mean
  const VqStepResult l1 = vq_step(s, z, decay, eps, true, /*ema=*/false);
  const VqStepResult l4 = vq_step(s, z, decay, eps, true, /*ema=*/false, 4);
  EXPECT_TRUE(near(l4.after.ema_count, l1.after.ema_count, 1e-6));
  EXPECT_TRUE(near(l4.codebook_grad, l1.codebook_grad, 1e-7));
  EXPECT_EQ(l4.after.codebook, s.codebook);
  EXPECT_THROW(vq_step(s, z, decay, eps, true, true, 3), std::invalid_argument);  // 64 vectors in 3 parts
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
