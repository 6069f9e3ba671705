// gala-synth's library: a synthetic multi-embodiment benchmark written in the real raw
// layouts the converters read (DROID folders, joint logs, MANO sequences, EgoDex files),
// with labelled transitions (annotations.jsonl) and a conversion plan (synth.json).
// Everything is drawn from the seed: the same options write the same bytes.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/progress.h"
#include "core/side.h"
#include "core/status.h"
#include "synth/script.h"

namespace gala::synth {

struct SynthOptions {
  uint64_t seed = 0;
  std::string preset = "small";  ///< "small" (a demo) or "large" (for the tables)
  int episodes = 0;              ///< episodes per embodiment group; 0 = the preset's
  int frames = 0;                ///< frames per episode (≥ 24); 0 = the preset's
  /// Camera videos where each layout keeps them (DROID recordings/MP4, the MANO
  /// sequence's `video`, EgoDex's <k>.mp4), rendered from the episodes' geometry; joint
  /// logs have none.
  bool images = false;
  /// The shipped embodiments folder (robotiq_2f85, xhand_*, fourier_hand_*): joint names
  /// and limits come from these specs (the arm-mounted XHand's is written from xhand_right's).
  std::filesystem::path embodiments_dir = "embodiments";
  ProgressOptions progress;  ///< one line per group on stderr unless quiet
};

/// Episodes and frames of a preset. Errors: invalid_argument naming an unknown preset.
struct PresetSize {
  int episodes = 0, frames = 0;
};
Result<PresetSize> preset_size(const std::string& preset);

/// Frames of a human episode the converter must store invalid.
struct Dropout {
  Side side = Side::kRight;
  int start = 0, end = 0;  ///< frames [start, end], inclusive
  std::string kind;        ///< "missing" (no parameters / NaN joints) or "low_confidence" (EgoDex confidences 0.15)
};

/// One synthetic episode as the converter will see it.
struct EpisodeRecord {
  std::string id;            ///< the episode id gala-convert gives it
  std::string group;         ///< SynthGroup::name
  std::string embodiment;    ///< the converted episode's embodiment name
  Side side = Side::kRight;  ///< the side that performs the task
  std::string language;
  std::string raw;  ///< the raw file or folder, relative to OUT
  EpisodeScript script;
  std::vector<Dropout> dropouts;
};

/// One conversion: a raw format and embodiment, converted by one gala-convert command.
struct SynthGroup {
  std::string name;        ///< also the output folder name of its dataset
  std::string format;      ///< gala-convert subcommand
  std::string embodiment;  ///< converted embodiment name
  /// The gala-convert arguments without -o: subcommand, input glob and files relative to
  /// OUT, "-e {embodiments}/<spec>" (the placeholder the study driver substitutes).
  std::vector<std::string> convert_args;
  std::vector<std::string> episodes;  ///< ids, in order
  /// Whether the converted episodes carry a moving wrist pose T_ref_wrist (DROID, the human
  /// hands, an arm-mounted hand); false for the joint logs of a hand alone (the identity).
  bool wrist_pose = true;
};

struct SynthPlan {
  uint64_t seed = 0;
  std::string preset;
  int episodes_per_group = 0, frames = 0;
  bool images = false;
  std::vector<SynthGroup> groups;
  std::vector<EpisodeRecord> episodes;

  /// synth.json (docs/tools/gala-synth.md).
  nlohmann::json to_json() const;
  /// The lines of annotations.jsonl (docs/formats/annotations.md): each script span the
  /// embodiment shows ("thumb_opposition" on hands, "wrist_roll" in groups with a
  /// wrist_pose), for the performing side, left out where it touches a dropout.
  std::vector<nlohmann::json> annotations() const;
};

/// Writes the benchmark into `out` (created; a folder holding a synth.json has its raw/
/// replaced): raw/<group>/…, the arm-mounted hand's spec embodiments/xhand_right_arm/,
/// annotations.jsonl, synth.json. Errors: invalid_argument for
/// bad options (field named) or a non-empty `out` without synth.json, not_found for a missing
/// embodiment spec, io_error naming the file that could not be written.
Result<SynthPlan> write_benchmark(const std::filesystem::path& out, const SynthOptions& options);

}  // namespace gala::synth
