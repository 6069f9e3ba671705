// LeRobot datasets (v2.0/v2.1: one Parquet file and one MP4 per episode and camera;
// v3.0: many episodes per file) → episodes. An episode's rows become a JointLog (list
// columns such as observation.state become "<name>.<i>" columns, or modality.json slices)
// and go through the joint-log binding (io/joint_log.h): clouds per side, wrist poses
// from the spec's wrist_pose, native state and action. Language from the tasks, camera
// frames from the MP4s at each frame's timestamp. Layout: docs/formats/lerobot.md.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "io/joint_log.h"
#include "io/video.h"
#include "shard/episode.h"

namespace gala::io {

/// One feature of meta/info.json.
struct LeRobotFeature {
  std::string key;                 ///< "observation.state", "observation.images.ego_view"
  std::string dtype;               ///< "float32", "int64", "video", "image", "string", …
  std::vector<int64_t> shape;      ///< as listed (e.g. [44], [480, 640, 3])
  std::vector<std::string> names;  ///< element names: a flat list, or a mapping's one list (else empty)
};

/// Where one camera's frames of one episode are.
struct LeRobotVideo {
  std::string key;             ///< the video feature
  std::filesystem::path file;  ///< the MP4
  double from_s = 0;           ///< video time of the episode's frame at timestamp 0 (v3.0 from_timestamp)
  double to_s = -1;            ///< v3.0 to_timestamp (-1: not given)
};

/// One episode as the metadata describes it.
struct LeRobotEpisodeMeta {
  int64_t index = 0;               ///< episode_index
  int64_t length = 0;              ///< frames
  std::vector<std::string> tasks;  ///< the episode's tasks as listed
  std::filesystem::path data_file;
  int64_t dataset_from = -1, dataset_to = -1;  ///< v3.0: global index range [from, to) of its rows
  std::vector<LeRobotVideo> videos;            ///< one per video feature
};

/// A dataset's metadata (meta/), read once per dataset.
struct LeRobotDataset {
  std::filesystem::path root;
  std::string name;     ///< the root folder's name
  std::string version;  ///< codebase_version: "v2.0", "v2.1" or "v3.0"
  double fps = 0;       ///< Hz
  std::string robot_type;
  std::vector<LeRobotFeature> features;      ///< in info.json order
  std::vector<std::string> video_keys;       ///< features of dtype "video", in order
  std::map<int64_t, std::string> tasks;      ///< task_index → task
  std::vector<LeRobotEpisodeMeta> episodes;  ///< sorted by index
  std::optional<Modality> modality;          ///< meta/modality.json (GR00T), when present
  bool v3() const { return version.rfind("v3", 0) == 0; }
  const LeRobotFeature* feature(std::string_view key) const;
  const LeRobotEpisodeMeta* episode(int64_t index) const;
};

/// Reads meta/info.json, the episodes (v2: meta/episodes.jsonl; v3: meta/episodes/*/
/// *.parquet), the tasks (v2: meta/tasks.jsonl; v3: meta/tasks.parquet) and
/// meta/modality.json when present. Errors name the file and key: no info.json
/// (not_found), a codebase_version other than v2.0, v2.1 or v3.0 (unsupported), a
/// missing or mistyped key (invalid_argument, field "/fps"), an episode line that is not
/// JSON (frame = its line number), a missing column of the episodes parquet.
Result<LeRobotDataset> load_lerobot_dataset(const std::filesystem::path& root);

/// load_lerobot_dataset once per root and process (thread-safe): the episodes of one
/// dataset share the metadata they were listed from.
Result<std::shared_ptr<const LeRobotDataset>> lerobot_dataset_cached(const std::filesystem::path& root);

/// How an episode's Parquet columns become joint-log columns.
struct LeRobotColumns {
  std::string state_vector = "observation.state";  ///< the native state vector
  std::string action_vector = "action";            ///< the native action vector
  /// Slices of the state and action vectors (GR00T modality.json): values named
  /// "<key>.<j>" and "action.<key>.<j>". Unset: the dataset's meta/modality.json unless
  /// `dataset_modality` is false.
  std::optional<Modality> modality;
  bool dataset_modality = true;
  /// Without slices, a vector's values are named by its info.json `names` (state:
  /// "<name>", action: "action.<name>", others "<vector>.<name>") when it has them, else
  /// "<vector>.<i>" (action: "action.<i>"); false: always by index.
  bool feature_names = true;
  std::string task_column = "task_index";  ///< per-row task indices into the tasks
};

/// The episode's rows as a joint log: "timestamp" as the times (s), every numeric
/// feature column but the bookkeeping ones (frame_index, episode_index, index, the task
/// column, next.*) named by `columns`, native_state and native_action the two vectors'
/// names, language the tasks of the rows' task indices (in order of appearance, joined
/// by "; "; without the task column the episode's listed tasks), attributes "lerobot"
/// (root, version, episode, data file, rows). Errors name the file and column: a
/// missing timestamp or vector column, a list whose length is not the feature's, a
/// row count other than the episode's length, a damaged Parquet file.
Result<JointLog> read_lerobot_joint_log(const LeRobotDataset& dataset, int64_t episode,
                                        const LeRobotColumns& columns = {});

struct LeRobotOptions {
  LeRobotColumns columns;
  /// Embodiments, limits, state/action columns, degrees (episode_id and language are
  /// set per episode; fps 0 = the dataset's; dataset empty = the dataset's folder name).
  JointEpisodeOptions episode = [] {
    JointEpisodeOptions o;
    o.dataset.clear();
    return o;
  }();
  bool images = false;  ///< decode the camera MP4s into JPEG streams
  /// Cameras to keep, by video key ("observation.images.ego_view") or stream name
  /// ("ego_view"); empty = all. A named camera whose video is missing fails the episode;
  /// others are skipped with a warning.
  std::vector<std::string> cameras;
  VideoJpegOptions video;           ///< resize width and JPEG quality
  double video_tolerance_s = 1e-4;  ///< largest |frame time − timestamp| accepted (LeRobot's own default)
  std::string id_prefix;            ///< episode id "<prefix>_episode_<index:06>"; empty = dataset name
};

/// Converts one batch input (lerobot_episode_input's form) through the cached metadata;
/// a plain folder fails with the reason its metadata cannot be read.
Result<shard::Episode> read_lerobot_input(const std::string& input, const LeRobotOptions& options);

/// Reads one episode: the joint log above through joint_log_episode (clouds, wrist
/// poses, state, action, limits), the episode id, language per episode, source_path the
/// data file, and with options.images one camera stream per video ("observation.images."
/// dropped from the name) whose frame f is the video frame at from_s + timestamp[f]
/// (nearest within video_tolerance_s; intrinsics unknown: zeros; no camera poses).
/// Errors as read_lerobot_joint_log and joint_log_episode, and per camera the video's
/// path and frame.
Result<shard::Episode> read_lerobot_episode(const LeRobotDataset& dataset, int64_t episode,
                                            const LeRobotOptions& options);

/// One episode of a dataset as a batch input: "<root>#episode_<index:06>" (sorts in
/// episode order; the unit of --part and resume).
std::string lerobot_episode_input(const std::filesystem::path& root, int64_t episode);

struct LeRobotEpisodeRef {
  std::filesystem::path root;
  int64_t episode = 0;  ///< -1: the whole folder (a dataset whose metadata could not be read)
};
/// Parses lerobot_episode_input's form, or a plain folder (episode -1). Errors:
/// invalid_argument naming the input for a bad "#episode_" suffix.
Result<LeRobotEpisodeRef> parse_lerobot_episode_input(std::string_view input);

/// Every episode of each dataset root (a folder with meta/info.json, or that file), as
/// inputs, sorted; `only` keeps those episode indices (an index no dataset has is an
/// error). A root whose metadata cannot be read is logged and listed as itself, so that
/// converting it fails that input with the reason while the other datasets go on.
Result<std::vector<std::string>> lerobot_episode_inputs(const std::vector<std::string>& roots,
                                                        const std::vector<int64_t>& only = {});

}  // namespace gala::io
