// Camera videos of the synthetic episodes: each frame of an episode (as the converter
// builds it) rendered by io::render_frame_jpeg, decoded and written as an MP4.
#include <fmt/format.h>

#include <cmath>

#include "render/image.h"
#include "render/video.h"
#include "synth/writers.h"

namespace gala::synth {

namespace fs = std::filesystem;

io::RenderOptions video_render_options(int width, int height) {
  io::RenderOptions o;
  o.camera = "synth_video";
  o.width = width;
  o.height = height;
  o.jpeg_quality = 95;  // decoded again before the MP4 encoder: keep the splats crisp
  o.point_radius_px = 1;
  return o;
}

shard::CameraIntrinsics droid_video_intrinsics() {
  return io::pinhole_intrinsics(kDroidVideoWidth, kDroidVideoHeight, video_render_options(1, 1).virtual_fov_deg);
}

shard::CameraIntrinsics human_recording_intrinsics() { return {736.6339, 736.6339, 960, 540}; }

shard::CameraIntrinsics human_video_intrinsics() {
  // the pixel-centre rule of io::scale_intrinsics: u' + 0.5 = s · (u + 0.5)
  const shard::CameraIntrinsics k = human_recording_intrinsics();
  const double sx = double(kHumanVideoWidth) / kHumanRecordingWidth,
               sy = double(kHumanVideoHeight) / kHumanRecordingHeight;
  return {k.fx * sx, k.fy * sy, sx * (k.cx + 0.5) - 0.5, sy * (k.cy + 0.5) - 0.5};
}

Status write_camera_video(const fs::path& mp4, const shard::Episode& episode, const io::RenderCamera& camera,
                          double fps) {
  const io::RenderOptions o = video_render_options(camera.width, camera.height);
  std::error_code ec;
  fs::create_directories(mp4.parent_path(), ec);
  if (ec) return io_error("cannot create the video folder: " + ec.message(), {.path = mp4.parent_path().string()});
  GALA_ASSIGN_OR_RETURN(render::VideoWriter video, render::VideoWriter::open(mp4, camera.width, camera.height, fps));
  for (int f = 0; f < episode.num_frames(); ++f) {
    GALA_ASSIGN_OR_RETURN(const std::string jpeg, io::render_frame_jpeg(episode, camera, f, o));
    auto image = render::decode_image(jpeg);
    if (!image.is_ok()) {
      Status st = image.status();
      return st.with(ErrorContext{.path = mp4.string(), .episode = episode.id, .frame = f});
    }
    GALA_RETURN_IF_ERROR(video.write(*image));
  }
  return video.close();
}

}  // namespace gala::synth
