// A start–goal pair of the pair sampler (lib/pairs/) before and after normalisation and
// augmentation, side by side.
#pragma once

#include <vector>

#include "core/status.h"
#include "pairs/sampler.h"
#include "preview/episode_pictures.h"
#include "render/image.h"
#include "render/view.h"

namespace gala::preview {

/// The three stages of a pair, left to right.
enum class PairStage {
  kStored,      ///< the stored clouds: metres, common frame
  kNormalized,  ///< N applied (PairInfo::normalization): the shared centre and scale
  kAugmented,   ///< A ∘ N applied (PairInfo::total): what the trainer sees
};

/// One panel of a pair picture.
struct PairPanel {
  PairStage stage = PairStage::kStored;
  bool goal = false;  ///< false: the emitted start, true: the emitted goal
  Side side = Side::kRight;
  int frame = 0;  ///< the stored frame drawn (reversal swaps start and goal)
  render::Viewport viewport;
};

struct PairPicture {
  render::Image image;
  pairs::PairInfo info;
  std::vector<PairPanel> panels;
};

/// Pair `global_index` of `sampler`'s stream (exactly the pair gala-pairs and gala-train
/// draw for that index) as a grid: one row per branch that carries a cloud (left, then
/// right; a duplicated single-arm branch is drawn from its source side and says so), six
/// panels per row: start and goal of each stage. Every panel of a stage shares one scale,
/// so start and goal compare directly. A stage's points are the stored clouds with that
/// stage's transform applied (all stored points, coloured by side and part); the common
/// frame's axes are drawn transformed the same way (origin T(0), axis k T(L e_k) − T(0),
/// L the stored stage's axis length), so the normalisation's shift and scale and the
/// augmentation's rotation show. Errors: the sampler's (fill) and bad options.
Result<PairPicture> pair_picture(const pairs::PairSampler& sampler, int64_t global_index,
                                 const PictureOptions& options = {});

}  // namespace gala::preview
