// `gala-convert joints`: dexterous-hand joint logs (CSV, HDF5 + descriptor, GR00T-style
// modality slices) → hand-cloud shards. The work is in io/joint_log.h.
#include <filesystem>

#include "convert_common.h"
#include "core/file.h"
#include "io/conversion_setup.h"
#include "io/joint_log.h"
#include "tool_main.h"

namespace gala::tools {

ConvertCommand add_joints_command(CLI::App& app) {
  static ConvertCommon c;
  static RobotCli r;
  static std::string units = "rad", time_column = "time", time_unit = "s", descriptor, modality, dataset = "joint_log";
  static std::string embodiment_name, language, delimiter = ",";
  static std::string state_vector = "observation.state", action_vector = "action";
  static std::vector<std::string> state_columns, action_columns;
  static double fps = 0;
  static bool strict_columns = false;
  ConvertCommand cmd;
  cmd.app = app.add_subcommand("joints", "dexterous-hand joint logs (CSV, or HDF5 with a descriptor) to hand-cloud shards");
  add_common_options(cmd.app, &c);
  add_robot_options(cmd.app, &r, true);
  cmd.app->add_option("--units", units, "angle units of the joint columns (converted to radians)")
      ->check(CLI::IsMember({"rad", "deg"}))
      ->capture_default_str();
  cmd.app->add_option("--time-column", time_column, "CSV time column ('' for none: times from --fps)")->capture_default_str();
  cmd.app->add_option("--time-unit", time_unit, "unit of the CSV time column")
      ->check(CLI::IsMember({"s", "ms", "us", "ns"}))
      ->capture_default_str();
  cmd.app->add_option("--delimiter", delimiter, "CSV cell delimiter (one character; 'tab' for a tab)")->capture_default_str();
  cmd.app->add_option("--fps", fps, "nominal frame rate, Hz (0: from the times)")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd.app->add_option("--descriptor", descriptor, "JSON descriptor of an HDF5 log's datasets (required for .h5 inputs)");
  cmd.app->add_option("--modality", modality, "GR00T-style modality.json slicing the CSV's state and action vectors");
  cmd.app->add_option("--state-vector", state_vector, "CSV columns <name>.<i> that form the sliced state vector")
      ->capture_default_str();
  cmd.app->add_option("--action-vector", action_vector, "CSV columns <name>.<i> that form the sliced action vector")
      ->capture_default_str();
  cmd.app->add_option("--state-columns", state_columns, "native state columns (default: modality state, spec state_names, or the joints)")
      ->delimiter(',')
      ->allow_extra_args(false);
  cmd.app->add_option("--action-columns", action_columns, "native action columns (default: every action.* column)")
      ->delimiter(',')
      ->allow_extra_args(false);
  cmd.app->add_flag("--strict-columns", strict_columns, "fail on log columns that are not joints, state or action");
  cmd.app->add_option("--embodiment-name", embodiment_name, "embodiment name written into shards (default: names joined by '+')");
  cmd.app->add_option("--dataset", dataset, "dataset name written into shards")->capture_default_str();
  cmd.app->add_option("--language", language, "instruction for every episode (default: the log's own, if any)");
  cmd.run = [] {
    if (r.embodiments.empty() || r.embodiments.size() > 2)
      return report(usage_error("joints takes one or two --embodiment (one per side, or one with both sides)"));
    const char delim = delimiter == "tab" ? '\t' : delimiter.size() == 1 ? delimiter[0] : 0;
    if (!delim) return report(usage_error("--delimiter must be one character or 'tab'"));
    nlohmann::json config = {{"units", units}, {"time_column", time_column}, {"time_unit", time_unit},
                             {"delimiter", std::string(1, delim)}, {"fps", fps}, {"state_vector", state_vector},
                             {"action_vector", action_vector}, {"state_columns", state_columns},
                             {"action_columns", action_columns}, {"strict_columns", strict_columns},
                             {"embodiment_name", embodiment_name}, {"dataset", dataset}, {"language", language}};
    io::JointEpisodeOptions o;
    auto es = load_robot_setup(r, c.seed, &o.limits, &config);
    if (!es.is_ok()) return report(es.status());
    o.embodiments = *es;
    o.embodiment_name = embodiment_name;
    o.dataset = dataset;
    o.language = language;
    o.fps = fps;
    o.degrees = units == "deg";
    o.state_columns = state_columns;
    o.action_columns = action_columns;
    o.strict_columns = strict_columns;
    io::JointLogReadOptions read;
    read.csv.time_column = time_column;
    read.csv.time_unit = *io::parse_time_unit(time_unit);
    read.csv.delimiter = delim;
    read.csv.state_vector = state_vector;
    read.csv.action_vector = action_vector;
    // content hashes of the descriptor and modality files, not their paths
    for (const auto& [key, file] : {std::pair{"modality_xxh64", modality}, std::pair{"descriptor_xxh64", descriptor}}) {
      if (file.empty()) continue;
      Result<std::string> hash = io::file_content_hash(file);
      if (!hash.is_ok()) return report(not_found(std::string(key == std::string("modality_xxh64") ? "modality" : "descriptor") +
                                                     " file not found",
                                                 {.path = file}));
      config[key] = *hash;
    }
    if (!modality.empty()) {
      auto m = io::load_modality(modality);
      if (!m.is_ok()) return report(m.status());
      read.csv.modality = *m;
    }
    if (!descriptor.empty()) {
      auto d = io::load_hdf5_descriptor(descriptor);
      if (!d.is_ok()) return report(d.status());
      read.hdf5 = *d;
      if (d->modality) {
        nlohmann::json slices = nlohmann::json::object();
        for (const auto* group : {&d->modality->state, &d->modality->action})
          for (const auto& sl : *group) slices[group == &d->modality->state ? "state" : "action"][sl.key] = {sl.start, sl.end};
        config["descriptor_modality"] = slices;
      }
    }
    return run_conversion(c, "joints", config, [read, o](const std::string& input, int64_t) -> Result<std::vector<shard::Episode>> {
      GALA_ASSIGN_OR_RETURN(shard::Episode e, io::read_joint_log_episode(input, read, o));
      std::vector<shard::Episode> out;  // not an initializer list: that would copy the episode
      out.push_back(std::move(e));
      return out;
    });
  };
  return cmd;
}

}  // namespace gala::tools
