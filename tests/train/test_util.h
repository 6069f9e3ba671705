// Shared fixtures of the trainer tests: a small example dataset and tiny configurations.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "temp_dir.h"
#include "core/status.h"
#include "io/camera_render.h"
#include "shard/synthetic.h"
#include "train/config.h"

namespace gala::train::testing {

inline std::filesystem::path temp_dir() {
  static const auto dir = gala::test_support::scratch_dir("train_test");
  return dir;
}

/// 2 gripper + 2 hand episodes, 24 frames, 128 points; written once.
inline std::string dataset_dir() {
  static const std::string dir = [] {
    const auto d = temp_dir() / "ds";
    shard::ExampleDatasetOptions o;
    o.gripper_episodes = 2;
    o.hand_episodes = 2;
    o.episode.num_frames = 24;
    o.episode.num_points = 128;
    value_or_throw(shard::write_example_dataset(d.string(), o));
    return d.string();
  }();
  return dir;
}

/// An example dataset of `grippers` gripper and `hands` hand episodes, 24 frames, 128
/// points, seeded by `seed`, at temp_dir()/name; written once per name.
inline std::string example_dir(const std::string& name, int grippers, int hands, uint64_t seed) {
  const auto d = temp_dir() / name;
  if (std::filesystem::exists(d / "manifest.json")) return d.string();
  shard::ExampleDatasetOptions o;
  o.gripper_episodes = grippers;
  o.hand_episodes = hands;
  o.episode.num_frames = 24;
  o.episode.num_points = 128;
  o.episode.seed = seed;
  value_or_throw(shard::write_example_dataset(d.string(), o));
  return d.string();
}

/// Episodes of the example kinds with a rendered 32 × 32 camera stream ("synthetic_cam").
inline std::string visual_dataset_dir(const std::string& name, int grippers, int hands, int frames) {
  const auto d = temp_dir() / name;
  if (std::filesystem::exists(d / "manifest.json")) return d.string();
  shard::ExampleDatasetOptions o;
  o.gripper_episodes = grippers;
  o.hand_episodes = hands;
  o.episode.num_frames = frames;
  o.episode.num_points = 128;
  o.prepare = [](shard::Episode& e) {
    io::RenderOptions r;
    r.width = r.height = 32;
    return io::add_rendered_camera(&e, r);
  };
  value_or_throw(shard::write_example_dataset(d.string(), o));
  return d.string();
}

/// A tiny model's configuration document over the test dataset.
inline nlohmann::json tiny_config(const std::string& output) {
  nlohmann::json j = nlohmann::json::parse(R"({
    "seed": 3, "device": "cpu", "threads": 1,
    "data": {"interval": {"unit": "frames", "min": 2, "max": 8}, "num_points": 64, "loader_threads": 1},
    "model": {"encoder": {"centroids": 8, "neighbours": 8, "width": 16}, "dim": 16, "heads": 2, "layers": 1,
              "latent_tokens": 2, "code_dim": 8, "codebook_size": 16, "ema_decay": 0.9, "restart_every": 5,
              "decoder_width": 32},
    "train": {"steps": 20, "batch_size": 8, "learning_rate": 0.003, "log_every": 5}
  })");
  j["output"] = output;
  j["data"]["dataset"] = dataset_dir();
  return j;
}

/// tiny_config with the visual branch over a rendered dataset (2 + 2 episodes, 24 frames).
inline nlohmann::json tiny_visual_config(const std::string& output) {
  nlohmann::json j = tiny_config(output);
  j["data"]["dataset"] = visual_dataset_dir("ds-visual", 2, 2, 24);
  j["data"]["camera"] = "synthetic_cam";
  j["data"]["image_size"] = 32;
  j["model"]["visual"] = {
      {"enabled", true}, {"width", 8}, {"latent_tokens", 2}, {"code_dim", 8}, {"codebook_size", 16}};
  return j;
}

}  // namespace gala::train::testing
