// Dataset and episode descriptions and their text rendering.
#include "shard/summary.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <map>

namespace gala::shard {

nlohmann::json describe_dataset(const Dataset& d) {
  nlohmann::json j;
  j["root"] = d.root();
  j["has_manifest"] = d.manifest().has_value();
  uint64_t bytes = 0, frames = 0;
  auto& shards = j["shards"] = nlohmann::json::array();
  for (int s = 0; s < d.num_shards(); ++s) {
    const auto& r = d.shard(s);
    const uint64_t size = r.trailer().file_size;
    bytes += size;
    frames += r.trailer().total_frames;
    shards.push_back({{"path", std::filesystem::path(r.path()).filename().string()},
                      {"size_bytes", size},
                      {"episodes", r.num_episodes()},
                      {"frames", r.trailer().total_frames},
                      {"compressed", (r.file_header().flags & 1u) != 0}});
  }
  j["by_embodiment"] = nlohmann::json::object();
  j["by_dataset"] = nlohmann::json::object();
  if (d.manifest()) {
    const auto m = d.manifest()->to_json();
    j["by_embodiment"] = m["counts"]["by_embodiment"];
    j["by_dataset"] = m["counts"]["by_dataset"];
    j["statistics"] = m["statistics"];
    j["tool_version"] = d.manifest()->tool_version;
    j["created_by"] = d.manifest()->created_by;
  }
  j["episodes"] = d.num_episodes();
  j["frames"] = frames;
  j["bytes"] = bytes;
  return j;
}

nlohmann::json describe_episode(const EpisodeView& e) {
  const auto& h = e.header();
  nlohmann::json j;
  for (const char* k :
       {"episode_id", "dataset", "embodiment", "embodiment_kind", "source_path", "language", "fps", "pose_frame",
        "num_frames", "num_points", "part_names", "state_names", "action_names", "cameras"})
    j[k] = h.at(k);
  const auto ts = e.timestamps_s();
  j["duration_s"] = ts.back() - ts.front();
  int valid[2] = {0, 0};
  float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int f = 0; f < e.num_frames(); ++f)
    for (const Side side : kSides) {
      if (!e.valid(f, side)) continue;
      ++valid[index_of(side)];
      const auto p = e.points(f, side);
      for (size_t i = 0; i < p.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], p[i]);
        hi[i % 3] = std::max(hi[i % 3], p[i]);
      }
    }
  j["valid_frames"] = {{"left", valid[0]}, {"right", valid[1]}};
  // per camera: frames that have an image, and whether per-frame poses are stored
  for (auto& c : j["cameras"]) {
    const std::string name = c.value("name", std::string());
    int images = 0;
    for (int f = 0; f < e.num_frames(); ++f) {
      const auto img = e.image(name, f);
      images += img.is_ok() && !img->empty();
    }
    c["frames_with_images"] = images;
    c["poses"] = e.has_camera_poses(name);
  }
  if (valid[0] + valid[1] > 0) j["points_extent_m"] = {{"min", {lo[0], lo[1], lo[2]}}, {"max", {hi[0], hi[1], hi[2]}}};
  auto& arrays = j["arrays"] = nlohmann::json::array();
  for (const auto& a : e.arrays())
    arrays.push_back({{"name", a.name}, {"dtype", dtype_name(a.dtype)}, {"shape", a.shape}});
  j["points_dtype"] = e.points_were_half() ? "f16" : "f32";
  return j;
}

std::string format_dataset_summary(const nlohmann::json& j) {
  std::string out = fmt::format("dataset {}: {} shards, {} episodes, {} frames, {:.1f} MB\n",
                                j["root"].get<std::string>(), j["shards"].size(), j["episodes"].get<int64_t>(),
                                j["frames"].get<uint64_t>(), double(j["bytes"].get<uint64_t>()) / 1e6);
  if (!j["by_embodiment"].empty()) {
    out += "by embodiment:\n";
    for (const auto& [k, v] : j["by_embodiment"].items())
      out += fmt::format("  {:<24} {:>8} episodes {:>10} frames\n", k, v["episodes"].get<uint64_t>(),
                         v["frames"].get<uint64_t>());
    out += "by dataset:\n";
    for (const auto& [k, v] : j["by_dataset"].items())
      out += fmt::format("  {:<24} {:>8} episodes {:>10} frames\n", k, v["episodes"].get<uint64_t>(),
                         v["frames"].get<uint64_t>());
  }
  if (j.contains("statistics")) {
    for (const auto& [name, s] : j["statistics"].items()) {
      const auto& c = s["clouds"];
      out += fmt::format("{}: {} valid clouds, max radius {:.3f} m\n", name, c["valid_clouds"].get<uint64_t>(),
                         c["max_radius_m"].get<double>());
      for (const char* which : {"state", "action"}) {
        const auto& v = s[which];
        if (v["names"].empty()) continue;
        out += fmt::format("  {} ({} dims):\n", which, v["names"].size());
        for (size_t d = 0; d < v["names"].size(); ++d) {
          const auto& x = v["dims"][d];
          out += fmt::format("    {:<22} mean {:>10.4f} std {:>9.4f} min {:>10.4f} max {:>10.4f}\n",
                             v["names"][d].get<std::string>(), x["mean"].get<double>(), x["std"].get<double>(),
                             x["min"].get<double>(), x["max"].get<double>());
        }
      }
    }
  }
  return out;
}

std::string format_episode_summary(const nlohmann::json& j) {
  std::string out =
      fmt::format("episode {} ({} / {}, {})\n", j["episode_id"].get<std::string>(), j["dataset"].get<std::string>(),
                  j["embodiment"].get<std::string>(), j["embodiment_kind"].get<std::string>());
  out += fmt::format("  source    {}\n", j["source_path"].get<std::string>());
  out += fmt::format("  language  {}\n", j["language"].get<std::string>());
  out += fmt::format("  frames    {} at {} fps ({:.2f} s), {} points per cloud ({})\n", j["num_frames"].get<int>(),
                     j["fps"].get<double>(), j["duration_s"].get<double>(), j["num_points"].get<int>(),
                     j["points_dtype"].get<std::string>());
  out += fmt::format("  valid     left {} frames, right {} frames\n", j["valid_frames"]["left"].get<int>(),
                     j["valid_frames"]["right"].get<int>());
  if (j.contains("points_extent_m")) {
    const auto& lo = j["points_extent_m"]["min"];
    const auto& hi = j["points_extent_m"]["max"];
    out += fmt::format("  extent    x [{:.3f}, {:.3f}] y [{:.3f}, {:.3f}] z [{:.3f}, {:.3f}] m\n", lo[0].get<double>(),
                       hi[0].get<double>(), lo[1].get<double>(), hi[1].get<double>(), lo[2].get<double>(),
                       hi[2].get<double>());
  }
  auto join = [](const nlohmann::json& a) {
    std::string s;
    for (const auto& x : a) s += (s.empty() ? "" : ", ") + x.get<std::string>();
    return s;
  };
  out += "  parts     " + join(j["part_names"]) + "\n";
  out += "  state     " + join(j["state_names"]) + "\n";
  out += "  action    " + join(j["action_names"]) + "\n";
  for (const auto& c : j["cameras"])
    out += fmt::format("  camera    {} {}x{}, images in {}/{} frames, {}\n", c["name"].get<std::string>(),
                       c["width"].get<int>(), c["height"].get<int>(), c.value("frames_with_images", 0),
                       j["num_frames"].get<int>(), c.value("poses", false) ? "pose per frame" : "no poses");
  return out;
}

}  // namespace gala::shard
