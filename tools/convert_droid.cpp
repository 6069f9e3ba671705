// `gala-convert droid`: raw DROID episode folders → gripper-cloud shards, plus the robot
// embodiment options shared with `joints`. The work is in io/droid.h and io/joint_log.h.
#include <filesystem>

#include "convert_common.h"
#include "core/file.h"
#include "io/conversion_setup.h"
#include "io/droid.h"
#include "tool_main.h"

namespace gala::tools {

void add_robot_options(CLI::App* sub, RobotCli* r, bool several) {
  sub->add_option("-e,--embodiment", r->embodiments,
                  several ? "embodiment folder or embodiment.yaml; give it twice for one per side "
                            "(e.g. xhand_left and xhand_right)"
                          : "embodiment folder or embodiment.yaml (e.g. <gala>/embodiments/robotiq_2f85)")
      ->required()
      ->allow_extra_args(false);  // one value per -e, so that inputs may follow
  sub->add_option("--model-dir", r->model_dir,
                  "folder against which the specs' relative `model` and `mesh_search_path` resolve (default: each spec's folder)");
  sub->add_option("--on-limit", r->on_limit, "joint values outside their limits: clamp (with a warning) or reject")
      ->check(CLI::IsMember({"clamp", "reject"}))
      ->capture_default_str();
  sub->add_option("--limit-tolerance", r->limit_tolerance, "values this far outside (rad or m) are clamped silently")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--num-points", r->num_points, "points per cloud (0: the spec's `points`)")->capture_default_str();
  sub->add_option("--fps-oversample", r->fps_oversample,
                  "k >= 2: per-frame farthest-point resampling of k x points instead of sample-once")
      ->capture_default_str();
  sub->add_flag("--cull-buried", r->cull_buried, "replace points buried inside other links (Embree; slower)");
  sub->add_flag("--no-cache", r->no_cache,
                "load the embodiments from their files, without the start-up cache (GALA_CACHE_DIR=off does the same)");
}

Result<std::vector<std::shared_ptr<const embodiment::Embodiment>>> load_robot_setup(const RobotCli& r, uint64_t seed,
                                                                                    io::LimitOptions* limits,
                                                                                    nlohmann::json* config) {
  if (r.fps_oversample == 1 || r.fps_oversample < 0) return usage_error("--fps-oversample must be 0 or at least 2");
  if (r.num_points < 0) return usage_error("--num-points must not be negative");
  GALA_ASSIGN_OR_RETURN(limits->policy, io::parse_limit_policy(r.on_limit));
  limits->tolerance = r.limit_tolerance;
  embodiment::LoadOptions lo;
  lo.points = r.num_points;
  lo.cloud.cull_buried = r.cull_buried;
  lo.cache = !r.no_cache;  // not in the config: the clouds are the same either way
  if (r.fps_oversample >= 2) {
    lo.cloud.mode = embodiment::CloudMode::kFarthestPoint;
    lo.cloud.fps_oversample = r.fps_oversample;
  }
  std::vector<std::shared_ptr<const embodiment::Embodiment>> out;
  nlohmann::json hashes = nlohmann::json::array();
  for (const auto& path : r.embodiments) {
    GALA_ASSIGN_OR_RETURN(embodiment::EmbodimentSpec spec, embodiment::load_spec(path, r.model_dir));
    // --seed moves the surface samples too (0 keeps the spec's own samples)
    spec.seed = io::spec_seed_under(spec.seed, seed);
    // content hashes, not paths: jobs on other machines see other paths
    nlohmann::json h = {{"name", spec.name}};
    for (const auto& [key, file] :
         {std::pair{"spec_xxh64", spec.spec_path}, std::pair{"model_xxh64", spec.model_path}}) {
      if (Result<std::string> hash = io::file_content_hash(file.string()); hash.is_ok()) h[key] = *hash;
    }
    hashes.push_back(std::move(h));
    GALA_ASSIGN_OR_RETURN(auto e, embodiment::Embodiment::from_spec(std::move(spec), lo));
    out.push_back(std::move(e));
  }
  config->update({{"embodiments", hashes},
                  {"on_limit", r.on_limit},
                  {"limit_tolerance", r.limit_tolerance},
                  {"num_points", r.num_points},
                  {"fps_oversample", r.fps_oversample},
                  {"cull_buried", r.cull_buried}});
  return out;
}

ConvertCommand add_droid_command(CLI::App& app) {
  static ConvertCommon c;
  static RobotCli r;
  static bool images = false, strict_video = false;
  static int image_width = 320, jpeg_quality = 90;
  static double fps = 15;
  static std::vector<std::string> cameras;
  static std::string intrinsics;
  ConvertCommand cmd;
  cmd.app = app.add_subcommand("droid", "raw DROID episodes (folders with trajectory.h5) to gripper-cloud shards");
  add_common_options(cmd.app, &c);
  add_robot_options(cmd.app, &r, false);
  cmd.app->add_flag("--images", images, "store camera frames from recordings/MP4 as JPEG");
  cmd.app->add_option("--image-width", image_width, "stored image width, pixels (0: the video's)")
      ->capture_default_str()
      ->check(CLI::Range(0, 8192));
  cmd.app->add_option("--jpeg-quality", jpeg_quality, "JPEG quality")->capture_default_str()->check(CLI::Range(1, 100));
  cmd.app->add_option("--camera", cameras, "cameras to keep: wrist, ext1, ext2 or a serial (default: all)")
      ->allow_extra_args(false);
  cmd.app->add_option("--intrinsics", intrinsics, "JSON {serial|name|*: [fx, fy, cx, cy]} at the video resolution");
  cmd.app->add_flag("--strict-video", strict_video, "fail an episode whose video has fewer frames than steps");
  cmd.app->add_option("--fps", fps, "nominal control rate, Hz")->capture_default_str()->check(CLI::PositiveNumber);
  cmd.run = [] {
    nlohmann::json config = {
        {"images", images}, {"image_width", image_width},  {"jpeg_quality", jpeg_quality}, {"cameras", cameras},
        {"fps", fps},       {"strict_video", strict_video}};
    if (r.embodiments.size() != 1) return report(usage_error("droid takes one --embodiment (the gripper)"));
    io::DroidOptions o;
    auto es = load_robot_setup(r, c.seed, &o.limits, &config);
    if (!es.is_ok()) return report(es.status());
    o.embodiment = es->front();
    auto k = io::load_camera_intrinsics(intrinsics);
    if (!k.is_ok()) return report(k.status());
    o.intrinsics = *k;
    if (!intrinsics.empty()) {
      nlohmann::json kj = nlohmann::json::object();
      for (const auto& [name, v] : o.intrinsics) kj[name] = {v.fx, v.fy, v.cx, v.cy};
      config["intrinsics"] = kj;
    }
    o.fps = fps;
    o.images = images;
    o.cameras = cameras;
    o.video.width = image_width;
    o.video.jpeg_quality = jpeg_quality;
    o.allow_short_video = !strict_video;
    return run_conversion(c, "droid", config,
                          [o](const std::string& input, int64_t) -> Result<std::vector<shard::Episode>> {
                            GALA_ASSIGN_OR_RETURN(shard::Episode e, io::read_droid_episode(input, o));
                            std::vector<shard::Episode> out;  // not an initializer list: that would copy the episode
                            out.push_back(std::move(e));
                            return out;
                          });
  };
  return cmd;
}

}  // namespace gala::tools
