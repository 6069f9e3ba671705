// `gala-convert joints`: dexterous-hand joint logs (CSV, HDF5 + descriptor, GR00T-style
// modality slices) → hand-cloud shards. The work is in io/joint_log.h.
#include <filesystem>

#include "convert_common.h"
#include "core/file.h"
#include "io/conversion_setup.h"
#include "io/joint_log.h"
#include "tool_main.h"

namespace gala::tools {

namespace {

// options of `joints` beyond the common and robot ones
struct JointsCli {
  std::string units = "rad", time_column = "time", time_unit = "s", descriptor, modality, dataset = "joint_log";
  std::string embodiment_name, language, delimiter = ",";
  std::string state_vector = "observation.state", action_vector = "action";
  std::vector<std::string> state_columns, action_columns;
  double fps = 0;
  bool strict_columns = false;
};

void add_joints_options(CLI::App* sub, JointsCli* j) {
  sub->add_option("--units", j->units, "angle units of the joint columns (converted to radians)")
      ->check(CLI::IsMember({"rad", "deg"}))
      ->capture_default_str();
  sub->add_option("--time-column", j->time_column, "CSV time column ('' for none: times from --fps)")
      ->capture_default_str();
  sub->add_option("--time-unit", j->time_unit, "unit of the CSV time column")
      ->check(CLI::IsMember({"s", "ms", "us", "ns"}))
      ->capture_default_str();
  sub->add_option("--delimiter", j->delimiter, "CSV cell delimiter (one character; 'tab' for a tab)")
      ->capture_default_str();
  sub->add_option("--fps", j->fps, "nominal frame rate, Hz (0: from the times)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--descriptor", j->descriptor, "JSON descriptor of an HDF5 log's datasets (required for .h5 inputs)");
  sub->add_option("--modality", j->modality, "GR00T-style modality.json slicing the CSV's state and action vectors");
  sub->add_option("--state-vector", j->state_vector, "CSV columns <name>.<i> that form the sliced state vector")
      ->capture_default_str();
  sub->add_option("--action-vector", j->action_vector, "CSV columns <name>.<i> that form the sliced action vector")
      ->capture_default_str();
  sub->add_option("--state-columns", j->state_columns,
                  "native state columns (default: modality state, spec state_names, or the joints)")
      ->delimiter(',')
      ->allow_extra_args(false);
  sub->add_option("--action-columns", j->action_columns, "native action columns (default: every action.* column)")
      ->delimiter(',')
      ->allow_extra_args(false);
  sub->add_flag("--strict-columns", j->strict_columns, "fail on log columns that are not joints, state or action");
  sub->add_option("--embodiment-name", j->embodiment_name,
                  "embodiment name written into shards (default: names joined by '+')");
  sub->add_option("--dataset", j->dataset, "dataset name written into shards")->capture_default_str();
  sub->add_option("--language", j->language, "instruction for every episode (default: the log's own, if any)");
}

// the options that shape the output, hashed into the manifest
nlohmann::json joints_config(const JointsCli& j, char delim) {
  return {{"units", j.units},
          {"time_column", j.time_column},
          {"time_unit", j.time_unit},
          {"delimiter", std::string(1, delim)},
          {"fps", j.fps},
          {"state_vector", j.state_vector},
          {"action_vector", j.action_vector},
          {"state_columns", j.state_columns},
          {"action_columns", j.action_columns},
          {"strict_columns", j.strict_columns},
          {"embodiment_name", j.embodiment_name},
          {"dataset", j.dataset},
          {"language", j.language}};
}

// the episode options other than the embodiments and their limits
io::JointEpisodeOptions episode_options(const JointsCli& j) {
  io::JointEpisodeOptions o;
  o.embodiment_name = j.embodiment_name;
  o.dataset = j.dataset;
  o.language = j.language;
  o.fps = j.fps;
  o.degrees = j.units == "deg";
  o.state_columns = j.state_columns;
  o.action_columns = j.action_columns;
  o.strict_columns = j.strict_columns;
  return o;
}

// CSV options, then the modality and descriptor files; `config` receives their content
// hashes (not their paths) and the descriptor's slices
Result<io::JointLogReadOptions> read_options(const JointsCli& j, char delim, nlohmann::json* config) {
  io::JointLogReadOptions read;
  read.csv.time_column = j.time_column;
  read.csv.time_unit = *io::parse_time_unit(j.time_unit);
  read.csv.delimiter = delim;
  read.csv.state_vector = j.state_vector;
  read.csv.action_vector = j.action_vector;
  for (const auto& [key, file] :
       {std::pair{"modality_xxh64", j.modality}, std::pair{"descriptor_xxh64", j.descriptor}}) {
    if (file.empty()) continue;
    Result<std::string> hash = io::file_content_hash(file);
    if (!hash.is_ok())
      return not_found(
          std::string(key == std::string("modality_xxh64") ? "modality" : "descriptor") + " file not found",
          {.path = file});
    (*config)[key] = *hash;
  }
  if (!j.modality.empty()) {
    GALA_ASSIGN_OR_RETURN(read.csv.modality, io::load_modality(j.modality));
  }
  if (!j.descriptor.empty()) {
    GALA_ASSIGN_OR_RETURN(const io::Hdf5LogDescriptor d, io::load_hdf5_descriptor(j.descriptor));
    read.hdf5 = d;
    if (d.modality) {
      nlohmann::json slices = nlohmann::json::object();
      for (const auto* group : {&d.modality->state, &d.modality->action})
        for (const auto& sl : *group)
          slices[group == &d.modality->state ? "state" : "action"][sl.key] = {sl.start, sl.end};
      (*config)["descriptor_modality"] = slices;
    }
  }
  return read;
}

}  // namespace

ConvertCommand add_joints_command(CLI::App& app) {
  static ConvertCommon c;
  static RobotCli r;
  static JointsCli j;
  ConvertCommand cmd;
  cmd.app =
      app.add_subcommand("joints", "dexterous-hand joint logs (CSV, or HDF5 with a descriptor) to hand-cloud shards");
  add_common_options(cmd.app, &c);
  add_robot_options(cmd.app, &r, true);
  add_joints_options(cmd.app, &j);
  cmd.run = [] {
    if (r.embodiments.empty() || r.embodiments.size() > 2)
      return report(usage_error("joints takes one or two --embodiment (one per side, or one with both sides)"));
    const char delim = j.delimiter == "tab" ? '\t' : j.delimiter.size() == 1 ? j.delimiter[0] : 0;
    if (!delim) return report(usage_error("--delimiter must be one character or 'tab'"));
    nlohmann::json config = joints_config(j, delim);
    io::JointEpisodeOptions o = episode_options(j);
    auto es = load_robot_setup(r, c.seed, &o.limits, &config);
    if (!es.is_ok()) return report(es.status());
    o.embodiments = *es;
    auto reading = read_options(j, delim, &config);
    if (!reading.is_ok()) return report(reading.status());
    return run_conversion(
        c, "joints", config,
        [read = *reading, o](const std::string& input, int64_t) -> Result<std::vector<shard::Episode>> {
          GALA_ASSIGN_OR_RETURN(shard::Episode e, io::read_joint_log_episode(input, read, o));
          std::vector<shard::Episode> out;  // not an initializer list: that would copy the episode
          out.push_back(std::move(e));
          return out;
        });
  };
  return cmd;
}

}  // namespace gala::tools
