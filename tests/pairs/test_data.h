// Small example datasets for the pair tests, written once per process into a temp folder.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "temp_dir.h"
#include "core/status.h"
#include "shard/reader.h"
#include "shard/synthetic.h"

namespace gala::pairs::testing {

/// 2 gripper + 2 hand episodes of 20 frames, 256 points, at 15 Hz.
inline const shard::Dataset& example_dataset() {
  static const shard::Dataset ds = [] {
    const auto dir = gala::test_support::scratch_dir("pairs_test");
    shard::ExampleDatasetOptions o;
    o.gripper_episodes = 2;
    o.hand_episodes = 2;
    o.episode.num_frames = 20;
    o.episode.num_points = 256;
    value_or_throw(shard::write_example_dataset(dir.string(), o));
    return value_or_throw(shard::Dataset::open(dir.string()));
  }();
  return ds;
}

/// Lossless PNG bytes of a BGR image (OpenCV's order), as a camera stream stores a frame:
/// decoded pixel values are exact.
inline std::string png(const cv::Mat& bgr) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", bgr, buf)) throw StatusError(internal_error("cannot encode a test PNG"));
  return std::string(buf.begin(), buf.end());
}

/// What a camera test dataset holds.
struct CameraDatasetSpec {
  std::string name;    ///< temp folder suffix (one dataset per name and process)
  std::string camera;  ///< stream name of episode "g0"
  int frames = 12, width = 16, height = 12;
  std::function<cv::Vec3b(int frame, int x, int y)> pixel;  ///< BGR value of each pixel
  int missing_frame = -1;                                   ///< a frame of g0 without an image
  bool second_without_camera = false;                       ///< add gripper "g1" with no camera
};

/// A gripper episode "g0" (64 points) with a PNG camera stream per `spec`, optionally
/// followed by "g1" without one; written into a temp folder and opened.
inline shard::Dataset camera_dataset(const CameraDatasetSpec& spec) {
  const auto dir = gala::test_support::scratch_dir("pairs_" + spec.name);
  shard::Episode e = shard::synthetic_gripper_episode("g0", {.num_frames = spec.frames, .num_points = 64});
  shard::CameraStream cam;
  cam.name = spec.camera;
  cam.width = spec.width;
  cam.height = spec.height;
  for (int f = 0; f < spec.frames; ++f) {
    cv::Mat m(spec.height, spec.width, CV_8UC3);
    for (int y = 0; y < spec.height; ++y)
      for (int x = 0; x < spec.width; ++x) m.at<cv::Vec3b>(y, x) = spec.pixel(f, x, y);
    cam.jpeg.push_back(f == spec.missing_frame ? std::string() : png(m));
  }
  e.cameras.push_back(cam);
  auto w = value_or_throw(shard::DatasetWriter::create(dir.string(), {}));
  throw_if_error(w.add(e));
  if (spec.second_without_camera)
    throw_if_error(w.add(shard::synthetic_gripper_episode("g1", {.num_frames = spec.frames, .num_points = 64})));
  value_or_throw(w.finish());
  return value_or_throw(shard::Dataset::open(dir.string()));
}

}  // namespace gala::pairs::testing
