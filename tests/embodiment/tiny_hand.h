// A tiny right hand written by the describe, render and gala-embodiment tests: a URDF
// whose root frame already is the common frame (fingers along +x, curling toward +z,
// thumb on -y), with a model mimic, a spec coupling and a prismatic joint, and its spec
// with a frame of the test's choosing.
#pragma once

#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace gala::embodiment::testing {

/// Joint limits of the tiny hand, as its URDF writes them (rad; pad_joint m).
struct TinyJoint {
  const char* name;
  const char* type;
  double lower, upper;
};
inline constexpr TinyJoint kTinyJoints[] = {
    {"index_joint", "revolute", -0.2, 1.6}, {"middle_joint", "revolute", -0.2, 1.6},
    {"ring_joint", "revolute", -0.2, 1.6},  {"thumb_joint", "revolute", 0.0, 1.2},
    {"pad_joint", "prismatic", 0.0, 0.004},
};
/// Extent of the hand's surfaces at the zero pose (metres, common frame = root frame):
/// palm box x 0…0.08, y ±0.04, z ±0.01; finger tips (spheres r 0.008) at x 0.124; thumb
/// tip at y −0.084; pad top at z 0.011.
inline constexpr double kTinyMin[3] = {0.0, -0.092, -0.01};
inline constexpr double kTinyMax[3] = {0.132, 0.04, 0.011};

inline std::string tiny_hand_urdf() {
  std::string fingers;
  const char* names[3] = {"index", "middle", "ring"};
  const double ys[3] = {-0.025, 0.0, 0.025};
  for (int f = 0; f < 3; ++f) {
    const std::string mimic = f == 2 ? R"(<mimic joint="middle_joint" multiplier="0.9" offset="0.05"/>)" : "";
    fingers += fmt::format(R"(
  <link name="{0}"><visual><origin xyz="0.02 0 0"/><geometry><box size="0.04 0.016 0.016"/></geometry></visual></link>
  <link name="{0}_tip"><visual><geometry><sphere radius="0.008"/></geometry></visual></link>
  <joint name="{0}_joint" type="revolute"><parent link="palm"/><child link="{0}"/><origin xyz="0.08 {1} 0"/>
    <axis xyz="0 -1 0"/><limit lower="-0.2" upper="1.6" effort="1" velocity="1"/>{2}</joint>
  <joint name="{0}_tip_joint" type="fixed"><parent link="{0}"/><child link="{0}_tip"/><origin xyz="0.044 0 0"/></joint>)",
                           names[f], ys[f], mimic);
  }
  return R"(<?xml version="1.0"?>
<robot name="tinyhand">
  <link name="wrist"/>
  <link name="palm"><visual><origin xyz="0.04 0 0"/><geometry><box size="0.08 0.08 0.02"/></geometry></visual></link>
  <joint name="palm_mount" type="fixed"><parent link="wrist"/><child link="palm"/></joint>
  <link name="pad"><visual><geometry><box size="0.03 0.03 0.002"/></geometry></visual></link>
  <joint name="pad_joint" type="prismatic"><parent link="palm"/><child link="pad"/><origin xyz="0.04 0 0.01"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="0.004" effort="1" velocity="1"/></joint>
  <link name="thumb"><visual><origin xyz="0 -0.02 0"/><geometry><box size="0.016 0.04 0.016"/></geometry></visual></link>
  <link name="thumb_tip"><visual><geometry><sphere radius="0.008"/></geometry></visual></link>
  <joint name="thumb_joint" type="revolute"><parent link="palm"/><child link="thumb"/><origin xyz="0.02 -0.04 0"/>
    <axis xyz="-1 0 0"/><limit lower="0" upper="1.2" effort="1" velocity="1"/></joint>
  <joint name="thumb_tip_joint" type="fixed"><parent link="thumb"/><child link="thumb_tip"/><origin xyz="0 -0.044 0"/></joint>)" +
         fingers + "\n</robot>\n";
}

/// The spec, side `side` ("right" is true to the model), with `frame` as the YAML of
/// /sides/<side>/frame (e.g. "{}" or "{rpy: [0, 0, 1.5707963267948966]}"); `model` is
/// the URDF path as the spec writes it.
inline std::string tiny_hand_spec(const std::string& frame, const std::string& side = "right",
                                  const std::string& model = "hand.urdf") {
  return fmt::format(R"(# written by the gala-embodiment tests
name: tinyhand
kind: dexterous_hand
model: {0}
points: 800
sides:
  {1}:
    root_link: wrist
    frame: {2}
    links: [palm, pad, index, index_tip, middle, middle_tip, ring, ring_tip, thumb, thumb_tip]
    tip_links: [index_tip, middle_tip, ring_tip, thumb_tip]
couplings:
  - {{joint: pad_joint, follows: middle_joint, multiplier: 0.002}}
)",
                     model, side, frame);
}

/// Writes hand.urdf and embodiment.yaml into `dir`; returns the spec's path.
inline std::filesystem::path write_tiny_hand(const std::filesystem::path& dir, const std::string& frame = "{}",
                                             const std::string& side = "right") {
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "hand.urdf") << tiny_hand_urdf();
  std::ofstream(dir / "embodiment.yaml") << tiny_hand_spec(frame, side);
  return dir / "embodiment.yaml";
}

/// The models folder of the real-robot tests: $GALA_TEST_MODELS, else the folder beside
/// the source tree (GALA_TEST_MODELS_DEFAULT).
inline std::filesystem::path test_models_dir() {
  if (const char* env = std::getenv("GALA_TEST_MODELS"); env && *env) return env;
#ifdef GALA_TEST_MODELS_DEFAULT
  return GALA_TEST_MODELS_DEFAULT;
#else
  return {};
#endif
}

/// The right Allegro spec of tests/fixtures/dex_urdf/allegro_hand_right (common frame:
/// +x = the wrist's +z toward the fingers, +z = the wrist's +x out of the palm) with its
/// model path made absolute in `allegro_dir`, and its frame replaced by `frame` if given.
inline std::string allegro_right_spec(const std::filesystem::path& allegro_dir, const std::string& frame = "") {
  std::ifstream in(std::filesystem::path(GALA_SOURCE_DIR) / "tests/fixtures/dex_urdf/allegro_hand_right/embodiment.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto replace_line = [&](const std::string& key, const std::string& value) {
    const size_t at = text.find(key);
    if (at == std::string::npos) return;
    text.replace(at, text.find('\n', at) - at, key + value);
  };
  replace_line("model: ", (allegro_dir / "allegro_hand_right.urdf").string());
  if (!frame.empty()) replace_line("frame: ", frame);
  return text;
}

}  // namespace gala::embodiment::testing
