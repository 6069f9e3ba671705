// The whole benchmark: the embodiment groups, their episodes (ids as the converters give
// them), the raw files, annotations.jsonl and synth.json.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <map>
#include <memory>

#include "core/file.h"
#include "core/rng.h"
#include "core/yaml.h"
#include "embodiment/embodiment.h"
#include "synth/synth.h"
#include "synth/writers.h"

namespace gala::synth {

namespace fs = std::filesystem;
namespace emb = gala::embodiment;

namespace {

// one embodiment group: which writer, which spec, where its raw files go
struct GroupDef {
  const char* name;
  const char* format;
  const char* spec;  // embodiment folder under embodiments_dir ("" for the MANO hand)
  Side side;         // the side a robot has; humans draw theirs per episode
  JointLogLayout layout;
  // "": the shipped spec as it is; else the name of an arm-mounted embodiment whose spec
  // gala-synth writes to OUT/embodiments/<arm>/ from the shipped `spec` (write_arm_spec)
  const char* arm = "";
};
constexpr std::array<GroupDef, 8> kGroups = {{
    {"droid_robotiq_2f85", "droid", "robotiq_2f85", Side::kRight, JointLogLayout::kNamedColumns},
    {"joints_xhand_left", "joints", "xhand_left", Side::kLeft, JointLogLayout::kNamedColumns},
    {"joints_xhand_right", "joints", "xhand_right", Side::kRight, JointLogLayout::kNamedColumns},
    {"joints_xhand_right_arm", "joints", "xhand_right", Side::kRight, JointLogLayout::kNamedColumns,
     "xhand_right_arm"},
    {"joints_fourier_hand_left", "joints", "fourier_hand_left", Side::kLeft, JointLogLayout::kGr00tVector},
    {"joints_fourier_hand_right", "joints", "fourier_hand_right", Side::kRight, JointLogLayout::kGr00tVector},
    {"mano", "mano", "", Side::kRight, JointLogLayout::kNamedColumns},
    {"egodex", "egodex", "", Side::kRight, JointLogLayout::kNamedColumns},
}};

// the converted episodes' embodiment; also the raw folder and id stem of a joint log group
std::string embodiment_of(const GroupDef& g) { return *g.arm ? g.arm : *g.spec ? g.spec : "mano"; }

// The arm-mounted hand's pose columns: an arm controller's flange pose (TCP without
// offset), millimetres and an x, y, z, w quaternion, as xArm and ROS drivers log them.
constexpr std::array<const char*, 3> kFlangePosition = {"flange.x", "flange.y", "flange.z"};
constexpr std::array<const char*, 4> kFlangeQuaternion = {"flange.qx", "flange.qy", "flange.qz", "flange.qw"};

// Writes OUT/embodiments/<arm>/embodiment.yaml: the shipped spec of g.spec (read as it
// is, so a change there carries over) renamed, with the hand's mount on the flange
// (`flange_to_root`: a 35 mm adapter, the hand turned 90° about the flange axis), the
// wrist pose from the flange columns and those columns appended to the state and action
// names. Its relative `model` resolves against the shipped spec's folder (LoadOptions /
// gala-convert --model-dir). JSON text: YAML reads it. Returns the spec file.
Result<fs::path> write_arm_spec(const fs::path& out, const fs::path& embodiments_dir, const GroupDef& g) {
  const fs::path shipped = embodiments_dir / g.spec / "embodiment.yaml";
  GALA_ASSIGN_OR_RETURN(const std::string text, read_file(shipped.string()));
  GALA_ASSIGN_OR_RETURN(YamlJson yaml, parse_yaml(text, "embodiment spec", {.path = shipped.string()}));
  nlohmann::json& spec = yaml.doc;
  const std::string side = to_string(g.side);
  spec["name"] = g.arm;
  spec["description"] = fmt::format("{}, mounted on an arm: the wrist pose is the logged flange pose (written by "
                                    "gala-synth from the shipped spec '{}')",
                                    spec.value("description", std::string(g.spec)), g.spec);
  spec["sides"][side]["flange_to_root"] = {{"xyz", {0, 0, 0.035}}, {"rpy", {0, 0, 1.5707963267948966}}};
  spec["sides"][side]["wrist_pose"] = {
      {"from", "columns"},
      {"of", "flange"},
      {"position", {{"columns", kFlangePosition}, {"unit", "mm"}}},
      {"rotation", {{"type", "quaternion"}, {"order", "xyzw"}, {"columns", kFlangeQuaternion}}}};
  for (const char* key : {"state_names", "action_names"}) {
    if (!spec.contains(key)) continue;
    for (const char* c : kFlangePosition) spec[key].push_back(c);
    for (const char* c : kFlangeQuaternion) spec[key].push_back(c);
  }
  const fs::path dir = out / "embodiments" / g.arm;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return io_error("cannot create the folder: " + ec.message(), {.path = dir.string()});
  const fs::path file = dir / "embodiment.yaml";
  GALA_RETURN_IF_ERROR(write_file_atomic(
      file.string(), fmt::format("# {} on an arm, written by gala-synth from {}/embodiment.yaml; its model resolves\n"
                                 "# against that folder: gala-convert --model-dir <embodiments>/{}\n{}\n",
                                 g.spec, g.spec, g.spec, spec.dump(2))));
  return file;
}

constexpr Purpose kHumanPurpose = Purpose(uint32_t(Purpose::kUser) + 2);  // side and dropouts of a human episode

const char* task_name(Task t) { return t == Task::kPickRotate ? "pick_rotate" : "pick_place"; }

// the group's gala-convert arguments (without -o), paths relative to OUT
std::vector<std::string> convert_args(const GroupDef& g, bool images) {
  const std::string fmt = g.format, spec = std::string("{embodiments}/") + g.spec;
  std::vector<std::string> a;
  if (fmt == "droid") a = {"droid", "raw/droid/*/trajectory.h5", "-e", spec};
  // the videos' own width (the converters' default, 320, would enlarge them); DROID's
  // files hold no intrinsics, the benchmark states them beside the episodes
  if (images && fmt == "droid")
    a.insert(a.end(), {"--images", "--image-width", std::to_string(kDroidVideoWidth), "--intrinsics",
                       "raw/droid/intrinsics.json"});
  const std::string raw = embodiment_of(g);
  if (fmt == "joints")
    a = {"joints",       fmt::format("raw/{}/*.h5", raw),
         "--descriptor", fmt::format("raw/{}/descriptor.json", raw),
         "-e",           *g.arm ? fmt::format("embodiments/{}", g.arm) : spec};
  // the written spec names the shipped model by a relative path
  if (*g.arm) a.insert(a.end(), {"--model-dir", spec});
  if (fmt == "mano") a = {"mano", "raw/mano/*.h5", "--synthetic-mano"};
  if (fmt == "egodex") a = {"egodex", "raw/egodex/*/*/*.hdf5", "--synthetic-mano"};
  if (images && (fmt == "mano" || fmt == "egodex"))
    a.insert(a.end(), {"--images", "--image-width", std::to_string(kHumanVideoWidth)});
  return a;
}

// id, raw path, side, script and dropouts of episode k of group g
EpisodeRecord make_episode(const GroupDef& g, int k, const SynthOptions& o, int frames) {
  EpisodeRecord e;
  const std::string fmt = g.format;
  e.group = g.name;
  e.embodiment = embodiment_of(g);
  if (fmt == "droid") e.id = fmt::format("droid-{:03d}", k);
  if (fmt == "joints") e.id = fmt::format("{}-{:03d}", e.embodiment, k);
  if (fmt == "mano") e.id = fmt::format("mano-{:03d}", k);
  // EgoDex ids are <split>_<task>_<k>: the task folder comes from the script, so the
  // script is keyed by a stand-in id first
  const std::string key = fmt == "egodex" ? fmt::format("egodex-{:03d}", k) : e.id;
  e.script = make_script(o.seed, key, frames);
  if (fmt == "egodex") e.id = fmt::format("synth_{}_{}", task_name(e.script.task), k);
  if (fmt == "droid") e.raw = "raw/droid/" + e.id;
  if (fmt == "joints") e.raw = fmt::format("raw/{}/{}.h5", e.embodiment, e.id);
  if (fmt == "mano") e.raw = "raw/mano/" + e.id + ".h5";
  if (fmt == "egodex") e.raw = fmt::format("raw/egodex/synth/{}/{}.hdf5", task_name(e.script.task), k);
  e.side = g.side;
  if (fmt == "mano" || fmt == "egodex") {
    Rng rng(o.seed, key, -1, -1, kHumanPurpose);
    e.side = rng.below(2) == 0 ? Side::kRight : Side::kLeft;
    // about a third of the human episodes lose the hand for a few frames while it
    // reaches (out of view), EgoDex ones sometimes only with low confidence instead
    const int reach_goal = e.script.spans.front().goal;
    if (rng.uniform() < 0.35 && reach_goal >= 5) {
      Dropout d;
      d.side = e.side;
      d.start = 1 + int(rng.below(uint64_t(std::max(1, reach_goal - 4))));
      d.end = std::min(reach_goal - 1, d.start + 2 + int(rng.below(3)));
      d.kind = fmt == "egodex" && rng.below(2) == 0 ? "low_confidence" : "missing";
      e.dropouts.push_back(d);
    }
  }
  e.language = instruction(e.script, e.side == Side::kLeft);
  return e;
}

Status write_episode(const fs::path& out, const GroupDef& g, const EpisodeRecord& e,
                     const std::shared_ptr<const emb::Embodiment>& spec, const io::HumanModels* models, uint64_t seed,
                     bool images) {
  const std::string fmt = g.format;
  const fs::path raw = out / e.raw;
  if (fmt == "droid") return write_droid_episode(raw, e, seed, images ? spec : nullptr);
  if (fmt == "joints") return write_joint_log(raw, *spec, g.layout, e, seed);
  std::error_code ec;
  fs::create_directories(raw.parent_path(), ec);
  if (ec) return io_error("cannot create the folder: " + ec.message(), {.path = raw.parent_path().string()});
  if (fmt == "mano") {
    // one human episode in five has no second hand at all
    Rng rng(seed, e.id, -1, -1, Purpose(uint32_t(kHumanPurpose) + 1));
    return write_mano_file(raw, e, *models, rng.uniform() >= 0.2, seed, images);
  }
  return write_egodex_file(raw, e, *models, seed, images);
}

bool touches_dropout(const EpisodeRecord& e, const Span& s) {
  for (const Dropout& d : e.dropouts)
    if (d.side == e.side && d.start <= s.goal && d.end >= s.start) return true;
  return false;
}

}  // namespace

Result<PresetSize> preset_size(const std::string& preset) {
  if (preset == "small") return PresetSize{7, 60};
  if (preset == "large") return PresetSize{80, 90};
  return invalid_argument(fmt::format("unknown preset '{}' (small or large)", preset), {.field = "preset"});
}

std::vector<nlohmann::json> SynthPlan::annotations() const {
  std::vector<nlohmann::json> out;
  std::map<std::string, bool> wrist_pose;
  for (const SynthGroup& g : groups) wrist_pose[g.name] = g.wrist_pose;
  for (const EpisodeRecord& e : episodes) {
    const bool fixed_wrist = !wrist_pose[e.group];        // a hand's joint log without an arm
    const bool gripper = e.group.rfind("droid_", 0) == 0;  // no thumb
    for (const Span& s : e.script.spans) {
      if ((s.label == "wrist_roll" && fixed_wrist) || (s.label == "thumb_opposition" && gripper)) continue;
      if (touches_dropout(e, s)) continue;
      out.push_back({{"episode", e.id},
                     {"start", s.start},
                     {"goal", s.goal},
                     {"label", s.label},
                     {"embodiment", e.embodiment},
                     {"side", to_string(e.side)}});
    }
  }
  return out;
}

nlohmann::json SynthPlan::to_json() const {
  nlohmann::json j = {{"format", "gala-synth"},
                      {"version", 1},
                      {"seed", seed},
                      {"preset", preset},
                      {"episodes_per_group", episodes_per_group},
                      {"frames", frames},
                      {"images", images},
                      {"annotations", "annotations.jsonl"}};
  j["groups"] = nlohmann::json::array();
  for (const SynthGroup& g : groups)
    j["groups"].push_back({{"name", g.name},
                           {"format", g.format},
                           {"embodiment", g.embodiment},
                           {"wrist_pose", g.wrist_pose},
                           {"output", g.name},
                           {"convert", g.convert_args},
                           {"episodes", g.episodes}});
  j["episodes"] = nlohmann::json::array();
  for (const EpisodeRecord& e : episodes) {
    nlohmann::json drops = nlohmann::json::array();
    for (const Dropout& d : e.dropouts)
      drops.push_back({{"side", to_string(d.side)}, {"start", d.start}, {"end", d.end}, {"kind", d.kind}});
    j["episodes"].push_back({{"id", e.id},
                             {"group", e.group},
                             {"embodiment", e.embodiment},
                             {"side", to_string(e.side)},
                             {"language", e.language},
                             {"task", task_name(e.script.task)},
                             {"object", e.script.object},
                             {"frames", e.script.num_frames},
                             {"raw", e.raw},
                             {"dropouts", drops}});
  }
  return j;
}

Result<SynthPlan> write_benchmark(const fs::path& out, const SynthOptions& o) {
  GALA_ASSIGN_OR_RETURN(const PresetSize size, preset_size(o.preset));
  SynthPlan plan;
  plan.seed = o.seed;
  plan.preset = o.preset;
  plan.episodes_per_group = o.episodes > 0 ? o.episodes : size.episodes;
  plan.frames = o.frames > 0 ? o.frames : size.frames;
  plan.images = o.images;
  if (plan.frames < 24) return invalid_argument("frames must be at least 24", {.field = "frames"});
  std::error_code ec;
  // a folder gala-synth wrote before is rewritten whole (other seeds name other EgoDex
  // task folders); any other non-empty folder is left alone
  if (fs::is_directory(out) && !fs::is_empty(out)) {
    if (!fs::exists(out / "synth.json"))
      return invalid_argument("the output folder is not empty and holds no synth.json", {.path = out.string()});
    fs::remove_all(out / "raw", ec);
    if (ec) return io_error("cannot clear the raw folder: " + ec.message(), {.path = (out / "raw").string()});
  }
  fs::create_directories(out / "raw", ec);
  if (ec) return io_error("cannot create the output folder: " + ec.message(), {.path = out.string()});
  GALA_ASSIGN_OR_RETURN(const io::HumanModels models, io::HumanModels::synthetic());
  Progress progress("gala-synth", int64_t(kGroups.size()) * plan.episodes_per_group, "episodes", o.progress);
  for (const GroupDef& g : kGroups) {
    std::shared_ptr<const emb::Embodiment> spec;
    if (*g.spec) {
      const fs::path dir = o.embodiments_dir / g.spec;
      if (!fs::exists(dir / "embodiment.yaml"))
        return not_found("no embodiment spec (give the shipped embodiments folder)", {.path = dir.string()});
      if (*g.arm) {
        GALA_ASSIGN_OR_RETURN(const fs::path arm, write_arm_spec(out, o.embodiments_dir, g));
        emb::LoadOptions load;
        load.model_dir = dir;
        GALA_ASSIGN_OR_RETURN(spec, emb::Embodiment::load(arm, load));
      } else {
        GALA_ASSIGN_OR_RETURN(spec, emb::Embodiment::load(dir));
      }
    }
    const std::string format = g.format;
    // the joint logs of a hand alone store the identity; DROID, the humans and an arm move the wrist
    SynthGroup group{g.name, g.format, embodiment_of(g), convert_args(g, o.images), {}, format != "joints" || *g.arm};
    if (format == "joints") {
      const fs::path folder = out / "raw" / embodiment_of(g);
      fs::create_directories(folder, ec);
      GALA_RETURN_IF_ERROR(write_joint_log_descriptor(folder, *spec, g.layout));
    }
    if (std::string(g.format) == "droid" && o.images) {
      const shard::CameraIntrinsics k = droid_video_intrinsics();
      const nlohmann::json intrinsics = {{kDroidCameraSerial, {k.fx, k.fy, k.cx, k.cy}}};
      fs::create_directories(out / "raw" / "droid", ec);
      GALA_RETURN_IF_ERROR(
          write_file_atomic((out / "raw" / "droid" / "intrinsics.json").string(), intrinsics.dump(2) + "\n"));
    }
    for (int k = 0; k < plan.episodes_per_group; ++k) {
      EpisodeRecord e = make_episode(g, k, o, plan.frames);
      GALA_RETURN_IF_ERROR(write_episode(out, g, e, spec, &models, o.seed, o.images));
      group.episodes.push_back(e.id);
      plan.episodes.push_back(std::move(e));
      progress.add();
    }
    plan.groups.push_back(std::move(group));
  }
  progress.finish();
  std::string lines;
  for (const nlohmann::json& a : plan.annotations()) lines += a.dump() + "\n";
  GALA_RETURN_IF_ERROR(write_file_atomic((out / "annotations.jsonl").string(), lines));
  GALA_RETURN_IF_ERROR(write_file_atomic((out / "synth.json").string(), plan.to_json().dump(2) + "\n"));
  return plan;
}

}  // namespace gala::synth
