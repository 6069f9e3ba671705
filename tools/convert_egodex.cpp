// `gala-convert egodex`: native EgoDex HDF5 files → shards of wrist-frame hand clouds
// through a per-frame MANO fit (io/egodex_file.h).
#include "convert_common.h"
#include "io/egodex_file.h"
#include "tool_main.h"

namespace gala::tools {

ConvertCommand add_egodex_command(CLI::App& app) {
  static ConvertCommon c;
  static HandCli h;
  static double min_confidence = 0.5, max_residual_mm = 10.0;
  static int iterations = 30;
  static std::string camera_axes = "auto";
  ConvertCommand cmd;
  cmd.app =
      app.add_subcommand("egodex", "native EgoDex HDF5 files to hand-cloud shards (MANO fitted to the skeletons)");
  add_common_options(cmd.app, &c);
  add_hand_options(cmd.app, &h);
  cmd.app
      ->add_option("--min-confidence", min_confidence, "frames whose mean joint confidence is below this are invalid")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd.app
      ->add_option("--max-residual-mm", max_residual_mm, "frames whose mean fit error is above this (mm) are invalid")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd.app->add_option("--fit-iterations", iterations, "Levenberg-Marquardt iterations per frame")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd.app
      ->add_option("--camera-axes", camera_axes, "axes of transforms/camera (auto: OpenCV unless hands lie at z < 0)")
      ->check(CLI::IsMember({"auto", "opencv", "arkit"}))
      ->capture_default_str();
  cmd.run = [] {
    nlohmann::json config = nlohmann::json::object();
    io::HumanConvertOptions o;
    Result<io::HumanModels> models = load_hand_setup(h, c.seed, &o, &config);
    if (!models.is_ok()) return report(models.status());
    io::EgoDexConvertOptions e;
    e.fit.min_mean_confidence = min_confidence;
    e.fit.max_residual_mm = max_residual_mm;
    e.fit.max_iterations = iterations;
    e.camera_axes = camera_axes == "opencv"  ? io::EgoDexCameraAxes::kOpenCv
                    : camera_axes == "arkit" ? io::EgoDexCameraAxes::kArkit
                                             : io::EgoDexCameraAxes::kAuto;
    config.update({{"min_confidence", min_confidence},
                   {"max_residual_mm", max_residual_mm},
                   {"fit_iterations", iterations},
                   {"camera_axes", camera_axes}});
    const io::HumanModels& m = *models;
    return run_conversion(c, "egodex", config,
                          [&m, o, e](const std::string& input, int64_t) -> Result<std::vector<shard::Episode>> {
                            GALA_ASSIGN_OR_RETURN(shard::Episode ep, io::convert_egodex(input, m, e, o));
                            return std::vector<shard::Episode>{std::move(ep)};
                          });
  };
  return cmd;
}

}  // namespace gala::tools
