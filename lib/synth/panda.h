// The Franka Emika Panda arm that carries DROID's gripper: forward and inverse kinematics
// of its seven joints, so that the synthetic DROID logs record joint positions a Panda
// would need for the flange poses they log.
//
// The chain is the modified (Craig) Denavit–Hartenberg table Franka publishes for the
// Panda, base frame panda_link0 to the flange panda_link8 (metres, radians):
//
//   joint   a (m)     d (m)   alpha (rad)
//   1       0         0.333   0
//   2       0         0       −π/2
//   3       0         0.316   +π/2
//   4       0.0825    0       +π/2
//   5      −0.0825    0.384   −π/2
//   6       0         0       +π/2
//   7       0.088     0       +π/2
//   flange  0         0.107   0
//
// At q = 0 the flange is at (0.088, 0, 0.926) m, its z axis pointing down.
#pragma once

#include <array>

#include <Eigen/Geometry>

#include "core/status.h"

namespace gala::synth {

/// Joint positions of the seven arm joints, radians.
using PandaJoints = std::array<double, 7>;

/// Franka's joint limits, radians.
inline constexpr PandaJoints kPandaLowerRad = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
inline constexpr PandaJoints kPandaUpperRad = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
/// Franka's "ready" posture: the flange above the table in front of the base, pointing
/// down. The inverse kinematics pulls its redundant degree of freedom towards it.
inline constexpr PandaJoints kPandaReadyRad = {0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398};

/// T_base_flange (panda_link0 → panda_link8) at joint positions `q`.
Eigen::Isometry3d panda_forward(const PandaJoints& q);

/// Joint positions within the limits whose flange pose is `T_base_flange` to 1e-9 m and
/// 1e-9 rad, found by damped least squares from `seed` (the previous frame's solution
/// keeps a trajectory on one branch) with the redundancy pulled towards kPandaReadyRad.
/// Errors: invalid_argument when no solution is found from `seed` (out of reach, or
/// only outside the limits), with the remaining position and orientation error.
Result<PandaJoints> panda_inverse(const Eigen::Isometry3d& T_base_flange, const PandaJoints& seed);

}  // namespace gala::synth
