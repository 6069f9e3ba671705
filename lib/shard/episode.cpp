// Episode allocation and shape checks.
#include "shard/episode.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

namespace gala::shard {

void Episode::resize(int frames) {
  const size_t t = size_t(frames);
  timestamps_s.assign(t, 0.0);
  valid.assign(t * kNumSides, 0);
  points.assign(t * kNumSides * num_points * 3, 0.f);
  part_ids.assign(t * kNumSides * num_points, 0);
  T_ref_wrist.assign(t * kNumSides * 16, 0.0);
  state.assign(t * state_names.size(), 0.f);
  action.assign(t * action_names.size(), 0.f);
}

bool Episode::has_side(Side side) const {
  for (int f = 0; f < num_frames(); ++f)
    if (is_valid(f, side)) return true;
  return false;
}

Status Episode::check_shapes() const {
  auto bad = [&](const std::string& field, const std::string& what) {
    return invalid_argument(what, ErrorContext{.episode = id, .field = field});
  };
  if (id.empty()) return invalid_argument("episode id is empty", {.field = "id"});
  if (dataset.empty()) return bad("dataset", "dataset name is empty");
  if (embodiment.empty()) return bad("embodiment", "embodiment name is empty");
  if (embodiment_kind != "human_hand" && embodiment_kind != "dexterous_hand" && embodiment_kind != "gripper")
    return bad("embodiment_kind",
               "embodiment kind '" + embodiment_kind + "' is not one of human_hand, dexterous_hand, gripper");
  if (pose_frame != "camera" && pose_frame != "world")
    return bad("pose_frame", "pose frame '" + pose_frame + "' is not camera or world");
  if (!(fps > 0)) return bad("fps", fmt::format("fps {} is not positive", fps));
  if (num_points <= 0) return bad("num_points", "num_points must be positive");
  const size_t t = timestamps_s.size();
  if (t == 0) return bad("timestamps_s", "episode has no frames");
  auto need = [&](const char* field, size_t have, size_t want) -> Status {
    if (have != want) return bad(field, fmt::format("has {} values, expected {} for {} frames", have, want, t));
    return Status::ok();
  };
  const size_t n = size_t(num_points);
  GALA_RETURN_IF_ERROR(need("valid", valid.size(), t * kNumSides));
  GALA_RETURN_IF_ERROR(need("points", points.size(), t * kNumSides * n * 3));
  GALA_RETURN_IF_ERROR(need("part_ids", part_ids.size(), t * kNumSides * n));
  GALA_RETURN_IF_ERROR(need("T_ref_wrist", T_ref_wrist.size(), t * kNumSides * 16));
  GALA_RETURN_IF_ERROR(need("state", state.size(), t * state_names.size()));
  GALA_RETURN_IF_ERROR(need("action", action.size(), t * action_names.size()));
  for (const auto& cam : cameras) {
    if (cam.name.empty()) return bad("cameras", "camera stream without a name");
    if (cam.jpeg.size() != t)
      return bad("cameras/" + cam.name, fmt::format("has {} images for {} frames", cam.jpeg.size(), t));
    if (cam.has_poses()) {
      const std::string field = "camera_poses/" + cam.name;
      if (cam.T_ref_camera.size() != t * 16)
        return bad(field, fmt::format("has {} values, expected {} for {} frames (or none)", cam.T_ref_camera.size(),
                                      t * 16, t));
      for (size_t f = 0; f < t; ++f)
        for (size_t k = 0; k < 16; ++k)
          if (!std::isfinite(cam.T_ref_camera[f * 16 + k]))
            return invalid_argument(
                fmt::format("camera '{}' pose is not finite ({})", cam.name, cam.T_ref_camera[f * 16 + k]),
                ErrorContext{.episode = id, .frame = int64_t(f), .field = field});
    }
  }
  return Status::ok();
}

int64_t first_non_increasing(std::span<const double> values, int64_t from) {
  for (int64_t f = std::max<int64_t>(from, 1); f < int64_t(values.size()); ++f)
    if (!(values[size_t(f)] > values[size_t(f) - 1])) return f;
  return -1;
}

}  // namespace gala::shard
