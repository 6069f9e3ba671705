// `gala-convert mano`: gala MANO sequence files (HOI4D, HaMeR/WiLoR exports) → shards of
// wrist-frame hand clouds, plus the hand options shared with `egodex`. The work is in
// io/human_convert.h.
#include <filesystem>

#include "convert_common.h"
#include "core/file.h"
#include "io/conversion_setup.h"
#include "io/human_convert.h"
#include "tool_main.h"

namespace gala::tools {

void add_hand_options(CLI::App* sub, HandCli* h) {
  sub->add_option("--mano-model", h->model_dir,
                  "folder with mano_right.h5 and mano_left.h5 (scripts/mano_pkl_to_h5.py)");
  sub->add_option("--mano-right", h->right, "right MANO model file (instead of --mano-model)");
  sub->add_option("--mano-left", h->left, "left MANO model file (instead of --mano-model)");
  sub->add_flag("--synthetic-mano", h->synthetic, "use gala's synthetic hand model (demos and tests; not a real hand)");
  sub->add_flag("--images", h->images, "store camera frames from the paired video as JPEG");
  sub->add_option("--image-width", h->image_width, "stored image width, pixels")
      ->capture_default_str()
      ->check(CLI::Range(16, 8192));
  sub->add_option("--jpeg-quality", h->jpeg_quality, "JPEG quality")->capture_default_str()->check(CLI::Range(1, 100));
  sub->add_flag("--mirror-left", h->mirror_left, "store left clouds mirrored to right-hand chirality (y -> -y)");
  sub->add_option("--rotation", h->rotation, "wrist rotation in the native action")
      ->check(CLI::IsMember({"axis-angle", "rot6d"}))
      ->capture_default_str();
  sub->add_option("--part-labels", h->part_labels, "part ids: finger segments or MANO joints")
      ->check(CLI::IsMember({"segments", "joints"}))
      ->capture_default_str();
  sub->add_option("--num-points", h->num_points, "points per hand and frame")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--fps-oversample", h->fps_oversample, "k >= 2: per-frame farthest-point resampling of k x points")
      ->capture_default_str();
}

Result<io::HumanModels> load_hand_setup(const HandCli& h, uint64_t seed, io::HumanConvertOptions* o,
                                        nlohmann::json* config) {
  o->seed = seed;
  o->images = h.images;
  o->image_width = h.image_width;
  o->jpeg_quality = h.jpeg_quality;
  o->cloud.num_points = h.num_points;
  o->cloud.fps_oversample = h.fps_oversample;
  o->cloud.mirror_left_to_right = h.mirror_left;
  o->cloud.action_rotation = h.rotation == "rot6d" ? human::RotationFormat::kRot6d : human::RotationFormat::kAxisAngle;
  o->cloud.part_labels = h.part_labels == "joints" ? human::PartLabels::kJoints : human::PartLabels::kFingerSegments;
  config->update({{"images", h.images},
                  {"image_width", h.image_width},
                  {"jpeg_quality", h.jpeg_quality},
                  {"mirror_left", h.mirror_left},
                  {"rotation", h.rotation},
                  {"part_labels", h.part_labels},
                  {"num_points", h.num_points},
                  {"fps_oversample", h.fps_oversample}});
  if (h.fps_oversample == 1 || h.fps_oversample < 0) return usage_error("--fps-oversample must be 0 or at least 2");
  if (h.synthetic) {
    if (!h.model_dir.empty() || !h.right.empty() || !h.left.empty())
      return usage_error("--synthetic-mano and a MANO model file exclude each other");
    (*config)["mano_model"] = "synthetic";
    return io::HumanModels::synthetic();
  }
  std::string right = h.right, left = h.left;
  if (!h.model_dir.empty()) {
    if (!right.empty() || !left.empty())
      return usage_error("--mano-model and --mano-right/--mano-left exclude each other");
    right = (std::filesystem::path(h.model_dir) / "mano_right.h5").string();
    left = (std::filesystem::path(h.model_dir) / "mano_left.h5").string();
  }
  if (right.empty() || left.empty())
    return usage_error("a MANO model is required: --mano-model DIR, --mano-right and --mano-left, or --synthetic-mano");
  // content hashes, not paths: jobs on other machines see other paths
  for (const auto& [key, path] : {std::pair{"mano_right_xxh64", right}, std::pair{"mano_left_xxh64", left}}) {
    Result<std::string> hash = io::file_content_hash(path);
    if (!hash.is_ok()) return io_error("cannot read the MANO model file", {.path = path});
    (*config)[key] = *hash;
  }
  return io::HumanModels::load(right, left);
}

ConvertCommand add_mano_command(CLI::App& app) {
  static ConvertCommon c;
  static HandCli h;
  ConvertCommand cmd;
  cmd.app = app.add_subcommand("mano", "gala MANO sequence files (HOI4D, HaMeR/WiLoR exports) to hand-cloud shards");
  add_common_options(cmd.app, &c);
  add_hand_options(cmd.app, &h);
  cmd.run = [] {
    nlohmann::json config = nlohmann::json::object();
    io::HumanConvertOptions o;
    Result<io::HumanModels> models = load_hand_setup(h, c.seed, &o, &config);
    if (!models.is_ok()) return report(models.status());
    const io::HumanModels& m = *models;
    return run_conversion(c, "mano", config,
                          [&m, o](const std::string& input, int64_t) -> Result<std::vector<shard::Episode>> {
                            GALA_ASSIGN_OR_RETURN(shard::Episode e, io::convert_mano_sequence(input, m, o));
                            return std::vector<shard::Episode>{std::move(e)};
                          });
  };
  return cmd;
}

}  // namespace gala::tools
