// The shared gala-convert driver and the `merge` and `synthetic` subcommands.
#include "convert_common.h"

#include <cstdio>

#include "core/hash.h"
#include "core/log.h"
#include "io/camera_render.h"
#include "io/conversion_setup.h"
#include "shard/synthetic.h"
#include "tool_main.h"

namespace gala::tools {

void add_common_options(CLI::App* sub, ConvertCommon* c) {
  sub->add_option("inputs", c->inputs, "raw inputs: paths, glob patterns, @list files")->required();
  sub->add_option("-o,--output", c->output, "output dataset folder")->required();
  sub->add_option("--part", c->part, "this job's part i/N of the batch (0-based)")->capture_default_str();
  sub->add_option("--group-size", c->group_size, "inputs per group (the unit of partitioning and resume)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_flag("--stop-on-error", c->stop_on_error, "stop at the first bad input instead of skipping it");
  sub->add_flag("--no-resume", c->no_resume, "redo groups that are already converted");
  sub->add_option("--codec", c->codec, "block compression")
      ->check(CLI::IsMember({"none", "zstd"}))
      ->capture_default_str();
  sub->add_option("--zstd-level", c->zstd_level, "zstd level with --codec zstd (1 fastest … 19 smallest)")
      ->capture_default_str()
      ->check(CLI::Range(1, 19));
  sub->add_option("--points-dtype", c->points_dtype, "point storage type")
      ->check(CLI::IsMember({"f32", "f16"}))
      ->capture_default_str();
  sub->add_option("--max-shard-mib", c->max_shard_mib, "shard size cap (MiB)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("-j,--threads", c->threads, "inputs converted in parallel (0: all cores)");
  auto* isolate = sub->add_flag("--isolate", c->isolate,
                                "convert each input in its own process: a reader that crashes or hangs on a damaged "
                                "file fails that input only");
  sub->add_option("--input-timeout", c->input_timeout_s,
                  "with --isolate: kill an input's process after this many seconds")
      ->check(CLI::PositiveNumber)
      ->needs(isolate);
  sub->add_option("--seed", c->seed, "global seed of the conversion's random choices")->capture_default_str();
  auto* render = sub->add_option("--render-camera", c->render_camera,
                                 "add a camera stream of this name rendered from the clouds (real JPEGs; "
                                 "io::add_rendered_camera), e.g. for the visual branch on data without video");
  sub->add_option("--render-size", c->render_size, "with --render-camera: image width and height, pixels")
      ->capture_default_str()
      ->check(CLI::Range(8, 4096))
      ->needs(render);
  sub->add_flag("-q,--quiet", c->quiet, "no progress output");
}

int run_conversion(const ConvertCommon& c, const std::string& format, const nlohmann::json& config,
                   const shard::ConvertFn& convert) {
  auto inputs = shard::expand_inputs(c.inputs);
  if (!inputs.is_ok()) return report(inputs.status());
  return run_conversion_on(c, *inputs, format, config, convert);
}

int run_conversion_on(const ConvertCommon& c, const std::vector<std::string>& inputs, const std::string& format,
                      const nlohmann::json& format_config, const shard::ConvertFn& format_convert) {
  nlohmann::json config = format_config;
  shard::ConvertFn convert = format_convert;
  if (!c.render_camera.empty()) {
    const io::RenderOptions render{.camera = c.render_camera, .width = c.render_size, .height = c.render_size};
    if (const Status st = io::check_render_options(render); !st.is_ok()) return report(st);
    config["render_camera"] = {{"name", c.render_camera}, {"size", c.render_size}};
    convert = [render, format_convert](const std::string& input, int64_t index) -> Result<std::vector<shard::Episode>> {
      GALA_ASSIGN_OR_RETURN(std::vector<shard::Episode> episodes, format_convert(input, index));
      for (auto& e : episodes) {
        const Status st = io::add_rendered_camera(&e, render);
        if (!st.is_ok()) return Status(st).with_path(input);
      }
      return episodes;
    };
  }
  auto part = shard::parse_part(c.part);
  if (!part.is_ok()) return report(part.status());
  shard::BatchOptions o;
  o.part_index = part->first;
  o.part_count = part->second;
  o.inputs_per_group = c.group_size;
  o.stop_on_error = c.stop_on_error;
  o.resume = !c.no_resume;
  o.threads = c.threads;
  o.isolate = c.isolate;
  o.input_timeout_s = c.input_timeout_s;
  o.progress.quiet = c.quiet;
  o.writer.shard.codec = c.codec == "zstd" ? shard::Codec::kZstd : shard::Codec::kNone;
  o.writer.shard.points_dtype = c.points_dtype == "f16" ? shard::DType::kF16 : shard::DType::kF32;
  o.writer.shard.zstd_level = c.zstd_level;
  o.writer.shard.max_shard_bytes = uint64_t(c.max_shard_mib * 1024 * 1024);
  o.writer.created_by = "gala-convert " + format;
  o.writer.config_hash = io::conversion_config_hash({.format = format,
                                                     .seed = c.seed,
                                                     .codec = c.codec,
                                                     .points_dtype = c.points_dtype,
                                                     .zstd_level = c.zstd_level,
                                                     .group_size = c.group_size,
                                                     .converter = config});
  auto r = shard::run_batch(inputs, c.output, convert, o);
  if (!r.is_ok()) return report(r.status());
  log::info(
      "part {}/{}: {} inputs, {} converted, {} already done, {} failed; {} episodes, {} frames in {:.1f} s{}",
      o.part_index, o.part_count, r->inputs, r->converted, r->resumed, r->failures.size(), r->episodes, r->frames,
      r->seconds,
      r->groups_retried ? fmt::format(" ({} groups with earlier failures converted again)", r->groups_retried) : "");
  for (const auto& m : r->masked) {
    // a side with no valid frame at all is worth a warning; partial masking is routine
    if (m.side_empty())
      log::warn("masked: {}, episode {}: {}", m.input, m.episode, m.to_string());
    else
      log::info("masked: {}, episode {}: {}", m.input, m.episode, m.to_string());
  }
  for (const auto& f : r->failures) log::error("failed input: {}", f.status.to_string());
  if (o.part_count == 1) {
    auto m = shard::finalize_batch(c.output);
    if (!m.is_ok()) return report(m.status());
    log::info("wrote {} with {} episodes in {} shards", c.output + "/manifest.json", m->episodes.size(),
              m->shards.size());
  } else {
    log::info("when every part is done, run: gala-convert merge {}", c.output);
  }
  return r->failures.empty() ? 0 : 1;
}

ConvertCommand add_merge_command(CLI::App& app) {
  static std::string output;
  static bool allow_missing = false;
  ConvertCommand cmd;
  cmd.app = app.add_subcommand("merge", "merge the group manifests of finished --part jobs into manifest.json");
  cmd.app->add_option("output", output, "dataset folder the jobs wrote")->required();
  cmd.app->add_flag("--allow-missing", allow_missing, "merge even if some groups are not converted yet");
  cmd.run = [] {
    auto m = shard::finalize_batch(output, "shard", allow_missing);
    if (!m.is_ok()) return report(m.status());
    auto failed = shard::recorded_failures(output);
    if (!failed.is_ok()) return report(failed.status());
    for (const auto& f : *failed) log::warn("not in the dataset, failed input: {}", f.status.message());
    log::info("wrote {}/manifest.json: {} episodes, {} frames, {} shards", output, m->episodes.size(),
              m->total_frames(), m->shards.size());
    return 0;
  };
  return cmd;
}

ConvertCommand add_combine_command(CLI::App& app) {
  static std::string output;
  static std::vector<std::string> inputs;
  ConvertCommand cmd;
  cmd.app = app.add_subcommand(
      "combine", "one dataset over several converted ones: a manifest that points at their shards (nothing copied)");
  cmd.app->add_option("output", output, "folder of the combined manifest")->required();
  cmd.app->add_option("datasets", inputs, "dataset folders or manifest files, in order")->required();
  cmd.run = [] {
    auto m = shard::combine_datasets(inputs, output);
    if (!m.is_ok()) return report(m.status());
    log::info("wrote {}/manifest.json: {} datasets, {} episodes, {} frames, {} shards", output, inputs.size(),
              m->episodes.size(), m->total_frames(), m->shards.size());
    return 0;
  };
  return cmd;
}

ConvertCommand add_synthetic_command(CLI::App& app) {
  // Inputs are text files naming an episode kind ("gripper" or "hand") and optionally a
  // frame count: the smallest real batch, used by the examples and CLI tests.
  static ConvertCommon c;
  ConvertCommand cmd;
  cmd.app = app.add_subcommand("synthetic",
                               "synthetic episodes from text files saying 'gripper [frames]' or 'hand [frames]'");
  add_common_options(cmd.app, &c);
  cmd.run = [] {
    const uint64_t seed = c.seed;
    return run_conversion(
        c, "synthetic", nlohmann::json::object(),
        [seed](const std::string& input, int64_t index) -> Result<std::vector<shard::Episode>> {
          GALA_ASSIGN_OR_RETURN(std::string text, read_file(input));
          char kind[16] = {0};
          int frames = 30;
          if (std::sscanf(text.c_str(), "%15s %d", kind, &frames) < 1 || frames < 1)
            return invalid_argument("expected 'gripper [frames]' or 'hand [frames]'", {.path = input});
          const std::string id = std::filesystem::path(input).stem().string();
          shard::SyntheticOptions so{.seed = io::input_seed(seed, index), .num_frames = frames};
          if (std::string(kind) == "gripper") {
            std::vector<shard::Episode> out;
            out.push_back(shard::synthetic_gripper_episode(id, so));
            return out;
          }
          if (std::string(kind) == "hand") {
            std::vector<shard::Episode> out;
            out.push_back(shard::synthetic_hand_episode(id, so));
            return out;
          }
          return invalid_argument("unknown synthetic kind '" + std::string(kind) + "'", {.path = input});
        });
  };
  return cmd;
}

}  // namespace gala::tools
