// DROID-layout trajectory.h5 for benchmarks (the dataset's group and dataset names; see
// docs/formats/droid.md).
#include "droid_raw.h"

#include <H5Cpp.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <mutex>
#include <vector>

#include "io/hdf5_util.h"

namespace gala::io::bench {
namespace {

void put(H5::Group g, const std::string& name, std::vector<hsize_t> shape, const std::vector<double>& v) {
  H5::DataSpace sp(int(shape.size()), shape.data());
  g.createDataSet(name, H5::PredType::IEEE_F64LE, sp).write(v.data(), H5::PredType::NATIVE_DOUBLE);
}

}  // namespace

void write_droid_raw_episode(const std::filesystem::path& dir, int steps, int variant, const std::string& uuid) {
  std::filesystem::create_directories(dir);
  std::lock_guard lock(hdf5_mutex());
  H5::H5File f((dir / "trajectory.h5").string(), H5F_ACC_TRUNC);
  H5::Group obs = f.createGroup("observation");
  H5::Group rs = obs.createGroup("robot_state");
  H5::Group ts = obs.createGroup("timestamp").createGroup("robot_state");
  H5::Group act = f.createGroup("action");
  const hsize_t T = hsize_t(steps);
  const double phase = 0.37 * variant;
  std::vector<double> cp, gp, jp, sec, ns, jv;
  for (int t = 0; t < steps; ++t) {
    const double s = double(t) / steps;
    // end-effector position (metres) and XYZ Euler angles (radians), base frame
    for (double x : {0.5 + 0.1 * s, 0.1 * std::sin(6 * s + phase), 0.3 - 0.1 * s, M_PI - 0.1 * s, 0.05 * s, 0.3 * s})
      cp.push_back(x);
    gp.push_back(0.5 - 0.5 * std::cos(4 * s + phase));  // 0 open … 1 closed
    for (int j = 0; j < 7; ++j) jp.push_back(0.2 * std::sin(s + j + phase));
    for (int j = 0; j < 7; ++j) jv.push_back(0.1 * std::cos(s + j + phase));
    const int64_t t_ns = int64_t(t) * 66666667;
    sec.push_back(double(1700000000 + t_ns / 1000000000));
    ns.push_back(double(t_ns % 1000000000));
  }
  put(rs, "cartesian_position", {T, 6}, cp);
  put(rs, "gripper_position", {T}, gp);
  put(rs, "joint_positions", {T, 7}, jp);
  put(ts, "robot_timestamp_seconds", {T}, sec);
  put(ts, "robot_timestamp_nanos", {T}, ns);
  put(act, "cartesian_position", {T, 6}, cp);
  put(act, "cartesian_velocity", {T, 6}, cp);
  put(act, "gripper_position", {T}, gp);
  put(act, "gripper_velocity", {T}, gp);
  put(act, "joint_position", {T, 7}, jp);
  put(act, "joint_velocity", {T, 7}, jv);
  std::ofstream(dir / ("metadata_" + uuid + ".json")) << R"({"uuid": ")" << uuid << R"(", "current_task": "bench"})";
}

}  // namespace gala::io::bench
