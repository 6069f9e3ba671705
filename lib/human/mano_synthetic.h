// A synthetic MANO-like model generated procedurally: the repository never holds MANO
// data, so tests, examples and benchmarks use this hand with MANO's arrays and tree.
#pragma once

#include <cstdint>

#include "human/mano_model.h"

namespace gala::human {

struct SyntheticManoOptions {
  /// Left model only: leave the x rows of shapedirs equal to the right model's, as in the
  /// official MANO_LEFT.pkl, so that fix_left_shapedirs has something to find.
  bool left_shapedirs_defect = false;
  /// Seed of the small pseudo-random parts (pose blend shapes, PCA basis completion).
  uint64_t seed = 0;
};

/// A procedural hand with MANO's array shapes and semantics: 778 vertices (a palm tube and
/// five finger tubes, 1532 faces), weights over the 16-joint tree, small localised pose
/// blend shapes, 10 shape blend shapes (scale, finger length, palm width, thickness, …), a
/// J_regressor that averages a vertex ring centred on each joint (so it reproduces the
/// joints exactly), an orthonormal PCA basis and a slightly flexed hands_mean. The
/// fingertip apex vertices sit at the smplx tip ids. Rest pose (right hand): wrist at the
/// origin, fingers along +x, palm facing −y, thumb toward −z; metres. The left model is the
/// exact mirror x → −x of the right one (faces re-wound).
ManoArrays make_synthetic_mano_arrays(Side side, const SyntheticManoOptions& options = {});

/// make_synthetic_mano_arrays followed by ManoModel::create.
Result<ManoModel> make_synthetic_mano(Side side, const SyntheticManoOptions& options = {});

}  // namespace gala::human
