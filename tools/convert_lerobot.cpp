// `gala-convert lerobot`: LeRobot datasets (v2.0, v2.1, v3.0) → shards, one batch input
// per episode (the unit of --part and resume). The work is in io/lerobot.h.
#include <charconv>
#include <filesystem>

#include "convert_common.h"
#include "io/conversion_setup.h"
#include "io/lerobot.h"
#include "tool_main.h"

namespace gala::tools {

namespace {

// options of `lerobot` beyond the common and robot ones
struct LeRobotCli {
  std::string units = "rad", modality, state_vector = "observation.state", action_vector = "action";
  std::string task_column = "task_index", dataset, embodiment_name, language, id_prefix;
  std::vector<std::string> state_columns, action_columns, cameras, episodes;
  bool no_modality = false, index_names = false, strict_columns = false, images = false;
  int image_width = 320, jpeg_quality = 90;
  double fps = 0, video_tolerance = 1e-4;
};

void add_lerobot_options(CLI::App* sub, LeRobotCli* l) {
  sub->add_option("--units", l->units, "angle units of the joint values (converted to radians)")
      ->check(CLI::IsMember({"rad", "deg"}))
      ->capture_default_str();
  sub->add_option("--modality", l->modality,
                  "GR00T modality.json slicing the state and action vectors (default: the dataset's meta/modality.json)");
  sub->add_flag("--no-modality", l->no_modality, "ignore the dataset's meta/modality.json");
  sub->add_option("--state-vector", l->state_vector, "the feature that is the native state vector")
      ->capture_default_str();
  sub->add_option("--action-vector", l->action_vector, "the feature that is the native action vector")
      ->capture_default_str();
  sub->add_flag("--index-names", l->index_names,
                "name vector values <vector>.<i> even where meta/info.json gives their names");
  sub->add_option("--task-column", l->task_column, "column of per-row task indices (the language)")
      ->capture_default_str();
  sub->add_option("--state-columns", l->state_columns, "native state columns (default: the state vector's values)")
      ->delimiter(',')
      ->allow_extra_args(false);
  sub->add_option("--action-columns", l->action_columns, "native action columns (default: the action vector's values)")
      ->delimiter(',')
      ->allow_extra_args(false);
  sub->add_flag("--strict-columns", l->strict_columns, "fail on value columns that are not joints, state or action");
  sub->add_option("--episodes", l->episodes, "episode indices to convert (default: all)")
      ->delimiter(',')
      ->allow_extra_args(false);
  sub->add_flag("--images", l->images, "store camera frames from the MP4s as JPEG");
  sub->add_option("--image-width", l->image_width, "stored image width, pixels (0: the video's)")
      ->capture_default_str()
      ->check(CLI::Range(0, 8192));
  sub->add_option("--jpeg-quality", l->jpeg_quality, "JPEG quality")->capture_default_str()->check(CLI::Range(1, 100));
  sub->add_option("--camera", l->cameras, "cameras to keep: a video key or its name after observation.images.")
      ->allow_extra_args(false);
  sub->add_option("--video-tolerance", l->video_tolerance,
                  "largest accepted distance, s, between a frame's timestamp and the video frame shown")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--fps", l->fps, "nominal frame rate, Hz (0: the dataset's)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--embodiment-name", l->embodiment_name,
                  "embodiment name written into shards (default: names joined by '+')");
  sub->add_option("--dataset", l->dataset, "dataset name written into shards (default: the dataset's folder name)");
  sub->add_option("--language", l->language, "instruction for every episode (default: the episode's tasks)");
  sub->add_option("--id-prefix", l->id_prefix,
                  "episode ids are <prefix>_episode_<index> (default: the dataset's folder name)");
}

// the options that shape the output, hashed into the manifest
nlohmann::json lerobot_config(const LeRobotCli& l) {
  return {{"units", l.units},
          {"no_modality", l.no_modality},
          {"state_vector", l.state_vector},
          {"action_vector", l.action_vector},
          {"index_names", l.index_names},
          {"task_column", l.task_column},
          {"state_columns", l.state_columns},
          {"action_columns", l.action_columns},
          {"strict_columns", l.strict_columns},
          {"images", l.images},
          {"image_width", l.image_width},
          {"jpeg_quality", l.jpeg_quality},
          {"cameras", l.cameras},
          {"video_tolerance", l.video_tolerance},
          {"fps", l.fps},
          {"embodiment_name", l.embodiment_name},
          {"dataset", l.dataset},
          {"language", l.language},
          {"id_prefix", l.id_prefix}};
}

Result<std::vector<int64_t>> parse_episodes(const std::vector<std::string>& list) {
  std::vector<int64_t> out;
  for (const auto& s : list) {
    int64_t v = -1;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size() || v < 0)
      return usage_error("--episodes: '" + s + "' is not an episode index");
    out.push_back(v);
  }
  return out;
}

// everything but the embodiments and their limits; `config` receives the modality's hash
Result<io::LeRobotOptions> lerobot_options(const LeRobotCli& l, nlohmann::json* config) {
  io::LeRobotOptions o;
  o.columns.state_vector = l.state_vector;
  o.columns.action_vector = l.action_vector;
  o.columns.dataset_modality = !l.no_modality;
  o.columns.feature_names = !l.index_names;
  o.columns.task_column = l.task_column;
  if (!l.modality.empty()) {
    Result<std::string> hash = io::file_content_hash(l.modality);
    if (!hash.is_ok()) return not_found("modality file not found", {.path = l.modality});
    (*config)["modality_xxh64"] = *hash;
    GALA_ASSIGN_OR_RETURN(o.columns.modality, io::load_modality(l.modality));
  }
  o.episode.embodiment_name = l.embodiment_name;
  o.episode.dataset = l.dataset;
  o.episode.language = l.language;
  o.episode.fps = l.fps;
  o.episode.degrees = l.units == "deg";
  o.episode.state_columns = l.state_columns;
  o.episode.action_columns = l.action_columns;
  o.episode.strict_columns = l.strict_columns;
  o.images = l.images;
  o.cameras = l.cameras;
  o.video.width = l.image_width;
  o.video.jpeg_quality = l.jpeg_quality;
  o.video_tolerance_s = l.video_tolerance;
  o.id_prefix = l.id_prefix;
  return o;
}

}  // namespace

ConvertCommand add_lerobot_command(CLI::App& app) {
  static ConvertCommon c;
  static RobotCli r;
  static LeRobotCli l;
  ConvertCommand cmd;
  cmd.app = app.add_subcommand("lerobot", "LeRobot datasets (v2.0, v2.1, v3.0; folders with meta/info.json) to shards");
  add_common_options(cmd.app, &c);
  add_robot_options(cmd.app, &r, true);
  add_lerobot_options(cmd.app, &l);
  cmd.run = [] {
    if (r.embodiments.empty() || r.embodiments.size() > 2)
      return report(usage_error("lerobot takes one or two --embodiment (one per side, or one with both sides)"));
    nlohmann::json config = lerobot_config(l);
    auto o = lerobot_options(l, &config);
    if (!o.is_ok()) return report(o.status());
    auto es = load_robot_setup(r, c.seed, &o->episode.limits, &config);
    if (!es.is_ok()) return report(es.status());
    o->episode.embodiments = *es;
    auto only = parse_episodes(l.episodes);
    if (!only.is_ok()) return report(only.status());
    // dataset folders (paths, globs, @lists) → one input per episode
    auto roots = shard::expand_inputs(c.inputs);
    if (!roots.is_ok()) return report(roots.status());
    auto inputs = io::lerobot_episode_inputs(*roots, *only);
    if (!inputs.is_ok()) return report(inputs.status());
    return run_conversion_on(
        c, *inputs, "lerobot", config,
        [o = *o](const std::string& input, int64_t) -> Result<std::vector<shard::Episode>> {
          GALA_ASSIGN_OR_RETURN(shard::Episode e, io::read_lerobot_input(input, o));
          std::vector<shard::Episode> out;  // not an initializer list: that would copy the episode
          out.push_back(std::move(e));
          return out;
        });
  };
  return cmd;
}

}  // namespace gala::tools
