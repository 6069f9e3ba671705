// Dexterous-hand joint logs (CSV with a header, HDF5 through a JSON descriptor, GR00T-style
// modality.json slices) turned into episodes: logged joint values → embodiment clouds per
// side. Also the per-frame joint path the DROID reader shares (limits, NaN, clouds).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "embodiment/embodiment.h"
#include "shard/episode.h"

namespace gala::io {

/// What to do with a joint value outside its limits by more than the tolerance.
enum class LimitPolicy {
  kClamp,   ///< clamp into the limits; one warning per episode says how many and where first
  kReject,  ///< the episode fails, naming the frame, side, column and joint
};

struct LimitOptions {
  LimitPolicy policy = LimitPolicy::kClamp;
  double tolerance = 1e-6;  ///< radians or metres; values within it are clamped silently
};

/// Parses "clamp" or "reject".
Result<LimitPolicy> parse_limit_policy(std::string_view text);

/// Counts what enforce_limits() clamped in one episode (for the single warning).
struct LimitTally {
  int64_t values = 0, frames = 0;
  std::string first;  ///< "frame F, side S, joint 'j' = v outside [a, b]"
};

/// Applies `o` to the independent joints of `q` (one frame of `side`; unset when the
/// embodiment has both sides): violations beyond the tolerance fail with invalid_argument
/// "joint 'j' = v outside [a, b]" (kReject, with frame, side and field =
/// `field_of(joint)`), or are clamped and counted in `tally`
/// (kClamp); values within the tolerance are clamped silently. NaN is not handled here:
/// callers check their inputs first.
Status enforce_limits(const embodiment::Embodiment& e, std::span<double> q, const LimitOptions& o, int64_t frame,
                      std::optional<Side> side, const std::function<std::string(const std::string& joint)>& field_of,
                      LimitTally* tally);

/// Logs the one clamp warning of an episode (nothing when nothing was clamped).
void warn_clamped(const LimitTally& tally, const std::string& path, const std::string& episode);

/// Time units of a log's time column.
enum class TimeUnit { kSeconds, kMilliseconds, kMicroseconds, kNanoseconds };
/// Parses "s", "ms", "us" or "ns".
Result<TimeUnit> parse_time_unit(std::string_view text);
/// Seconds per unit (1, 1e-3, 1e-6, 1e-9).
double seconds_per(TimeUnit unit);

/// A table of logged values: T rows of named columns, plus per-row times.
struct JointLog {
  std::string path;                        ///< file it came from (for messages)
  std::vector<std::string> names;          ///< column names, in log order (time column excluded)
  std::vector<double> values;              ///< T × names.size(), row-major, as logged (NaN kept)
  std::vector<double> time_s;              ///< T times, seconds (empty: the log has none)
  std::string time_name;                   ///< column or dataset the times came from
  std::string language;                    ///< instruction, when the log carries one
  std::vector<std::string> native_state;   ///< columns of the log's own state vector (modality slices), in order
  std::vector<std::string> native_action;  ///< columns of the log's own action vector, in order
  std::string format;                      ///< "csv" or "hdf5"
  nlohmann::json attributes = nlohmann::json::object();  ///< file-level metadata

  int64_t rows() const { return names.empty() ? int64_t(time_s.size()) : int64_t(values.size() / names.size()); }
  /// Column index of `name`, or -1.
  int find(std::string_view name) const;
  double at(int64_t row, int col) const { return values[size_t(row) * names.size() + size_t(col)]; }
};

/// GR00T-style slice of a vector: values [start, end) are "<key>.0" … "<key>.<end−start−1>".
struct ModalitySlice {
  std::string key;
  int start = 0, end = 0;
};

/// meta/modality.json: slices of observation.state and of action.
struct Modality {
  std::vector<ModalitySlice> state;   ///< in file order
  std::vector<ModalitySlice> action;  ///< in file order
};

/// Reads a modality.json: either GR00T's grouped form {"state": {key: {start, end}},
/// "action": {...}, "video": …} (groups other than state and action are ignored) or a
/// flat {key: {start, end}} (taken as the state slices). Errors: invalid_argument naming
/// the file and the key (field "/state/right_hand/end": "expected an integer ≥ start").
Result<Modality> load_modality(const std::filesystem::path& path);
/// As load_modality, from JSON text; `display_path` names it in messages.
Result<Modality> parse_modality(const std::string& text, const std::string& display_path);

/// Names of a `dims`-long vector sliced by `slices`: "<prefix><key>.<i>" for covered
/// values, "<vector>.<i>" for values no slice covers. Errors: a slice beyond `dims`, or
/// two slices that overlap (invalid_argument naming both keys).
Result<std::vector<std::string>> slice_names(const std::vector<ModalitySlice>& slices, int64_t dims,
                                             const std::string& prefix, const std::string& vector);

struct CsvLogOptions {
  std::string time_column = "time";  ///< empty: the log has no times (the frame rate gives them)
  TimeUnit time_unit = TimeUnit::kSeconds;
  char delimiter = ',';
  /// With a modality: columns "<state_vector>.<i>" (or "<state_vector>[<i>]") are renamed
  /// "<key>.<j>" by the state slices, and "<action_vector>.<i>" → "action.<key>.<j>".
  std::optional<Modality> modality;
  std::string state_vector = "observation.state";
  std::string action_vector = "action";
};

/// Reads a CSV log: one header row of column names, one row per frame, numbers (empty
/// cells, "nan" and "NaN" read as NaN, checked later). Errors: invalid_argument with
/// path, frame (data row, 0-based) and field (column) for a bad number, a row with the
/// wrong number of cells, duplicate or empty column names, a missing time column.
Result<JointLog> read_joint_csv(const std::filesystem::path& path, const CsvLogOptions& options = {});

/// Where an HDF5 log keeps its columns (a JSON file; keys in docs/formats/joint-logs.md).
struct Hdf5LogDescriptor {
  std::string path;  ///< the descriptor file, for messages
  struct Columns {
    std::string dataset;             ///< (T,) or (T, k) numeric dataset
    std::vector<std::string> names;  ///< k names (empty: "<prefix><dataset basename>.<i>", or the basename for (T,))
    std::string prefix;              ///< prepended to every name (e.g. "action.")
  };
  std::string time_dataset;  ///< (T,) times; empty: none
  TimeUnit time_unit = TimeUnit::kSeconds;
  std::vector<Columns> columns;
  std::string state_vector;   ///< (T, D) dataset sliced by modality.state into "<key>.<i>"
  std::string action_vector;  ///< (T, D) dataset sliced by modality.action into "action.<key>.<i>"
  std::optional<Modality> modality;
  std::string language_attribute;  ///< root attribute holding the instruction (optional)
};

/// Reads a descriptor; relative paths in it (`modality`) resolve against its folder.
/// Errors: invalid_argument naming the file and key ("/columns/1/dataset: expected a string").
Result<Hdf5LogDescriptor> load_hdf5_descriptor(const std::filesystem::path& path);

/// Reads an HDF5 log through a descriptor. Errors: not_found "missing dataset 'x'",
/// invalid_argument for shapes ("dataset 'x' has shape (50, 11), expected (T, 12) for the
/// 12 names of /columns/0") and row counts that differ between datasets; path and field set.
Result<JointLog> read_joint_hdf5(const std::filesystem::path& path, const Hdf5LogDescriptor& descriptor);

/// How a joint log becomes an episode.
struct JointEpisodeOptions {
  /// One or two embodiments; each fills the sides it has (e.g. xhand_left + xhand_right,
  /// or one spec with both sides). A side given twice is an error.
  std::vector<std::shared_ptr<const embodiment::Embodiment>> embodiments;
  std::string embodiment_name;  ///< shard embodiment name (empty: the names joined by '+')
  std::string dataset = "joint_log";
  std::string episode_id;  ///< empty: the log file's stem
  std::string language;    ///< empty: the log's own
  double fps = 0;          ///< nominal rate, Hz; 0 = from the log's times (1 / median step)
  /// Angle columns (those bound to revolute or continuous joints, and their
  /// "action.<name>" twins) are in degrees: converted to radians for the clouds and in the
  /// stored state and action.
  bool degrees = false;
  LimitOptions limits;
  /// Native state columns; empty = the modality state slices when the log has them, else
  /// the spec's state_names when the log has them all, else the bound joint columns.
  std::vector<std::string> state_columns;
  /// Native action columns; empty = every column named "action.*", in log order.
  std::vector<std::string> action_columns;
  /// Columns that are neither time, joint, state nor action fail the episode
  /// (invalid_argument "unknown column 'x'") instead of one warning.
  bool strict_columns = false;
};

/// Builds the episode: per frame and side, q from the bound columns (radians after
/// `degrees`), limits per `limits`, the cloud in the side's common frame; the wrist pose
/// T_ref_wrist per the side's spec `wrist_pose`: by forward kinematics (T_base_wrist of the
/// arm joints in the log, pose_frame "world"), from pose columns (Embodiment::
/// bind_wrist_pose; pose_frame the declared frame), or the identity without one; sides
/// without an embodiment are invalid and zero. Pose columns are used columns (finite in
/// every row) and, with the default state, follow the joint columns in the state; their
/// lengths (and their "action." twins) are stored in metres. Timestamps are relative to the first frame (the first
/// logged time is kept in attributes "time_origin_s"). Errors name the path, episode,
/// frame, side and column: missing joint columns, NaN or Inf in a used column, limits
/// (kReject), times that do not increase, no times and no fps.
Result<shard::Episode> joint_log_episode(const JointLog& log, const JointEpisodeOptions& options);

/// Which reader a file needs and how: CSV (.csv, .txt) or HDF5 (.h5, .hdf5, with a descriptor).
struct JointLogReadOptions {
  CsvLogOptions csv;
  std::optional<Hdf5LogDescriptor> hdf5;  ///< required for HDF5 inputs
};

/// Reads `path` by its extension and builds the episode. Errors: unsupported for an
/// unknown extension, invalid_argument for an HDF5 log without a descriptor.
Result<shard::Episode> read_joint_log_episode(const std::filesystem::path& path, const JointLogReadOptions& read,
                                              const JointEpisodeOptions& options);

}  // namespace gala::io
