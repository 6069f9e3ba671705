// Fuzzes a raw DROID episode: the first byte picks 'T' trajectory.h5 (HDF5, mutated
// from a small valid file) or 'J' the metadata JSON beside it; the episode is converted
// with the shipped Robotiq 2F-85. Seeds: a valid trajectory and metadata.
#include <cmath>

#include "embodiment/embodiment.h"
#include "fuzz_util.h"
#include "io/droid.h"

namespace gala::fuzz {

namespace fs = std::filesystem;

namespace {
io::DroidOptions options;
fs::path episode() { return scratch() / "episode"; }

std::string metadata() {
  return R"({"uuid": "lab+1+2023-07-07", "current_task": "put the marker in the cup", "trajectory_length": 4})";
}

std::map<std::string, H5Data> trajectory(int T) {
  H5Data cp{{uint64_t(T), 6}, {}}, gp{{uint64_t(T)}, {}}, jp{{uint64_t(T), 7}, {}}, sec{{uint64_t(T)}, {}, true},
      ns{{uint64_t(T)}, {}, true}, ext{{uint64_t(T), 6}, {}};
  for (int f = 0; f < T; ++f) {
    for (double x : {0.45 + 0.01 * f, -0.1, 0.3, M_PI, 0.1, -0.5}) cp.values.push_back(x);
    gp.values.push_back(double(f) / (T - 1));
    for (int j = 0; j < 7; ++j) jp.values.push_back(0.1 * j + 0.01 * f);
    sec.values.push_back(1700000000.0);
    ns.values.push_back(double(f) * 66666667.0);
    for (double x : {0.3, -0.5, 0.4, -M_PI / 2, 0.0, -M_PI / 2}) ext.values.push_back(x);
  }
  return {{"observation/robot_state/cartesian_position", cp},
          {"observation/robot_state/gripper_position", gp},
          {"observation/robot_state/joint_positions", jp},
          {"action/cartesian_position", cp},
          {"action/gripper_position", gp},
          {"observation/timestamp/robot_state/robot_timestamp_seconds", sec},
          {"observation/timestamp/robot_state/robot_timestamp_nanos", ns},
          {"observation/camera_extrinsics/24400334_left", ext}};
}
}  // namespace

void init() {
  embodiment::LoadOptions lo;
  lo.points = 64;
  options.embodiment = value_or_throw(embodiment::Embodiment::load(source_dir() / "embodiments" / "robotiq_2f85", lo));
  fs::create_directories(episode());
  write_h5(episode() / "trajectory.h5", trajectory(4));
  throw_if_error(write_file_atomic((episode() / "metadata_lab.json").string(), metadata()));
}

void write_seeds(const fs::path& dir) {
  init();
  write_seed(dir, "trajectory.h5", "T" + value_or_throw(read_file((episode() / "trajectory.h5").string())));
  write_seed(dir, "metadata.json", "J" + metadata());
}

void run_one(const uint8_t* data, size_t size) {
  if (size == 0 || (data[0] != 'T' && data[0] != 'J')) return;
  const bool trajectory_input = data[0] == 'T';
  const std::string name = trajectory_input ? "trajectory.h5" : "metadata_lab.json";
  const std::string keep = value_or_throw(read_file((episode() / name).string()));
  write_scratch("episode/" + name, data + 1, size - 1);
  (void)io::read_droid_episode(episode(), options);
  throw_if_error(write_file_atomic((episode() / name).string(), keep));
}

}  // namespace gala::fuzz
