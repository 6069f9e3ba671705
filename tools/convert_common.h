// Options and driver shared by every `gala-convert <format>` subcommand: inputs, output,
// --part i/N, resume, error policy, shard options. Each format adds its own options and
// a converter function; the driver runs the batch and merges the manifest.
#pragma once

#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

#include "shard/batch.h"

namespace gala::embodiment {
class Embodiment;
}  // namespace gala::embodiment

namespace gala::io {
struct LimitOptions;
class HumanModels;
struct HumanConvertOptions;
}  // namespace gala::io

namespace gala::tools {

struct ConvertCommon {
  std::vector<std::string> inputs;  ///< paths, globs, @list files
  std::string output;
  std::string part = "0/1";
  int group_size = 64;
  bool stop_on_error = false;
  bool no_resume = false;
  bool quiet = false;
  std::string codec = "none";
  std::string points_dtype = "f32";
  int zstd_level = 3;  ///< with --codec zstd: 1 (fastest) … 19
  double max_shard_mib = 256;
  int threads = 0;
  bool isolate = false;        ///< each input in a child process (a crashing reader fails that input only)
  double input_timeout_s = 0;  ///< with isolate: seconds before a child is killed (0: no limit)
  uint64_t seed = 0;           ///< global seed of every random choice of the conversion
  std::string render_camera;   ///< "": none; else a camera stream of that name rendered from the clouds
  int render_size = 96;        ///< its image width and height, pixels
};

/// Adds the shared options to a subcommand.
void add_common_options(CLI::App* sub, ConvertCommon* c);

/// Expands the inputs, runs this job's part with `convert`, prints a summary, and — when
/// this is the only part — merges the manifest. `config` is the format's effective
/// configuration (hashed into the manifest's config_hash; must not contain paths that
/// differ between jobs). Returns the exit code: 0 ok, 1 some input failed, 2 usage.
int run_conversion(const ConvertCommon& c, const std::string& format, const nlohmann::json& config,
                   const shard::ConvertFn& convert);
/// As run_conversion, on inputs the format has expanded itself (c.inputs is not read):
/// `lerobot` turns each dataset folder into one input per episode.
int run_conversion_on(const ConvertCommon& c, const std::vector<std::string>& inputs, const std::string& format,
                      const nlohmann::json& config, const shard::ConvertFn& convert);

/// Registration of one format's subcommand; `run` is set to the function main calls
/// when the subcommand was chosen.
struct ConvertCommand {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

// one per format, each in its own tools/convert_<format>.cpp
ConvertCommand add_merge_command(CLI::App& app);
/// `combine OUT DATASET...`: one dataset over several converted ones (shard::combine_datasets).
ConvertCommand add_combine_command(CLI::App& app);
ConvertCommand add_rewrite_command(CLI::App& app);  ///< tools/convert_rewrite.cpp
ConvertCommand add_synthetic_command(CLI::App& app);
ConvertCommand add_mano_command(CLI::App& app);
ConvertCommand add_egodex_command(CLI::App& app);
ConvertCommand add_droid_command(CLI::App& app);
ConvertCommand add_joints_command(CLI::App& app);
#ifdef GALA_HAVE_LEROBOT
ConvertCommand add_lerobot_command(CLI::App& app);  ///< tools/convert_lerobot.cpp (built with Arrow)
#endif

// hand-model and cloud options shared by `mano` and `egodex` (defined in convert_mano.cpp)
struct HandCli {
  std::string model_dir, right, left;
  bool synthetic = false, images = false, mirror_left = false;
  int image_width = 320, jpeg_quality = 90, num_points = 1024, fps_oversample = 0;
  std::string rotation = "axis-angle", part_labels = "segments";
};
void add_hand_options(CLI::App* sub, HandCli* h);
/// Loads the models and fills `o`; `config` receives the options and model content hashes.
Result<io::HumanModels> load_hand_setup(const HandCli& h, uint64_t seed, io::HumanConvertOptions* o,
                                        nlohmann::json* config);

// robot embodiment options shared by `droid` and `joints` (defined in convert_droid.cpp)
struct RobotCli {
  std::vector<std::string> embodiments;  ///< folders or embodiment.yaml files
  std::string model_dir;                 ///< where the specs' relative model paths resolve (empty: beside each spec)
  std::string on_limit = "clamp";
  double limit_tolerance = 1e-6;
  int num_points = 0, fps_oversample = 0;
  bool cull_buried = false;
  bool no_cache = false;  ///< neither read nor write the start-up cache
};
void add_robot_options(CLI::App* sub, RobotCli* r, bool several);
/// Loads the embodiments and fills `limits`; `config` receives the options and spec/model content hashes.
Result<std::vector<std::shared_ptr<const embodiment::Embodiment>>> load_robot_setup(const RobotCli& r, uint64_t seed,
                                                                                    io::LimitOptions* limits,
                                                                                    nlohmann::json* config);

}  // namespace gala::tools
