// Unit detection by hand size and camera distance.
#include "human/units.h"

#include <fmt/format.h>

#include <algorithm>
#include <vector>

namespace gala::human {
namespace {
double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}
}  // namespace

Result<LengthUnit> detect_keypoint_unit(std::span<const Keypoints21> frames) {
  std::vector<double> sizes;
  for (const Keypoints21& k : frames) {
    const double d = (k.row(9) - k.row(0)).norm();
    if (std::isfinite(d) && d > 0) sizes.push_back(d);
  }
  if (sizes.empty())
    return invalid_argument("no frame has finite wrist and middle-MCP keypoints", {.field = "keypoints"});
  const double m = median(std::move(sizes));
  if (m >= 0.02 && m <= 0.3) return LengthUnit::kMetres;
  if (m >= 20 && m <= 300) return LengthUnit::kMillimetres;
  return invalid_argument(
      fmt::format("wrist to middle-MCP distance is {:.4g}: neither metres (0.02–0.3) nor millimetres (20–300)", m),
      {.field = "keypoints"});
}

LengthUnit detect_translation_unit(std::span<const Eigen::Vector3d> translations) {
  std::vector<double> n;
  for (const auto& t : translations)
    if (t.allFinite()) n.push_back(t.norm());
  if (n.empty()) return LengthUnit::kMetres;
  return median(std::move(n)) > 10.0 ? LengthUnit::kMillimetres : LengthUnit::kMetres;
}

}  // namespace gala::human
