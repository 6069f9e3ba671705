// Helpers shared by the embodiment tests: temporary folders, shipped-embodiment paths,
// posing a side into a point array.
#pragma once

#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "embodiment/embodiment.h"

namespace gala::embodiment::testing {

inline std::filesystem::path shipped(const std::string& name) {
  return std::filesystem::path(GALA_SOURCE_DIR) / "embodiments" / name;
}

/// A fresh folder under the system temp dir, removed when the object goes away.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ = std::filesystem::temp_directory_path() / ("gala_embodiment_" + tag + "_" + std::to_string(::getpid()) +
                                                      "_" + std::to_string(reinterpret_cast<uintptr_t>(this)));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path write(const std::string& rel, const std::string& text) const {
    const auto p = path_ / rel;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

 private:
  std::filesystem::path path_;
};

/// Points (N×3) and part ids of one side for positions q.
struct Posed {
  geometry::Points3f xyz;
  std::vector<uint8_t> parts;
};

inline Posed pose(const Embodiment& e, Side side, const std::vector<double>& q) {
  auto ws = e.make_workspace();
  Posed out;
  out.xyz.resize(e.num_points(), 3);
  out.parts.resize(e.num_points());
  EXPECT_TRUE(e.compute_cloud(q, side, *ws, {out.xyz.data(), size_t(out.xyz.size())}, out.parts).is_ok());
  return out;
}

/// Centroid of the points of the part named `link`.
inline Eigen::Vector3d part_centroid(const Embodiment& e, Side side, const Posed& p, const std::string& link) {
  const auto& names = e.cloud(side).part_names();
  const int part = int(std::find(names.begin(), names.end(), link) - names.begin());
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int n = 0;
  for (int i = 0; i < p.xyz.rows(); ++i)
    if (p.parts[i] == part) {
      sum += p.xyz.row(i).cast<double>().transpose();
      ++n;
    }
  EXPECT_GT(n, 0) << link;
  return n ? Eigen::Vector3d(sum / n) : sum;
}

inline std::vector<double> set_joints(const Embodiment& e, std::vector<double> q,
                                      const std::vector<std::pair<std::string, double>>& values) {
  for (const auto& [name, v] : values) {
    const int p = e.model().find_position(name);
    EXPECT_GE(p, 0) << name;
    if (p >= 0) q[p] = v;
  }
  return q;
}

}  // namespace gala::embodiment::testing
