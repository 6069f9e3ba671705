// gala-render: pictures of what gala made: contact sheets (PNG) and videos (MP4) of an
// episode's clouds, a start-goal pair before and after normalisation and augmentation,
// a grid of one frame per embodiment. The work is gala::preview.
#include <optional>

#include "preview/episode_pictures.h"
#include "preview/pair_picture.h"
#include "render/image.h"
#include "sampler_cli.h"
#include "shard/reader.h"
#include "tool_main.h"

namespace {

struct Common {
  std::string dataset, output, view, space = "common";
  std::optional<double> azimuth, elevation;
  gala::preview::PictureOptions picture;
};

void add_common(CLI::App* cmd, Common* c, const std::string& output_help) {
  cmd->add_option("dataset", c->dataset, "dataset folder, manifest.json or .gshard file")->required();
  cmd->add_option("output", c->output, output_help)->required();
  cmd->add_option("--view", c->view, "named view: top, side, front or oblique (default oblique)")
      ->check(CLI::IsMember({"top", "side", "front", "oblique"}));
  cmd->add_option("--azimuth", c->azimuth, "viewer azimuth about +z, degrees (0 = on +x; with --elevation)");
  cmd->add_option("--elevation", c->elevation, "viewer elevation above the x-y plane, degrees");
  cmd->add_option("--panel-px", c->picture.panel_px, "side of each panel, pixels")
      ->capture_default_str()
      ->check(CLI::Range(64, 2048));
  cmd->add_option("--point-radius", c->picture.point_radius_px, "point disc radius, pixels")
      ->capture_default_str()
      ->check(CLI::Range(0, 16));
  cmd->add_option("--axis-length", c->picture.axis_length_m, "length of the drawn axes, metres (0 = automatic)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
}

void add_episode_options(CLI::App* cmd, Common* c, std::string* episode) {
  cmd->add_option("-e,--episode", *episode, "episode id, or #N for the N-th episode (default #0)");
  cmd->add_option("--space", c->space, "common: each side in its common frame; reference: placed by T_ref_wrist")
      ->check(CLI::IsMember({"common", "reference"}))
      ->capture_default_str();
  cmd->add_option("--camera", c->picture.camera, "camera stream beside the clouds (default: the first; none: no camera)");
}

// the view and space options into PictureOptions
void finish_common(Common* c) {
  if (!c->view.empty()) c->picture.view = gala::value_or_throw(gala::render::named_view(c->view));
  if (c->azimuth || c->elevation) {
    if (!c->view.empty())
      throw gala::StatusError(gala::invalid_argument("--view and --azimuth/--elevation exclude each other"));
    c->picture.view = gala::render::view_from_angles(c->azimuth.value_or(-60), c->elevation.value_or(25));
  }
  c->picture.space = c->space == "reference" ? gala::preview::Space::kReference : gala::preview::Space::kCommon;
}

gala::shard::EpisodeView open_episode(const gala::shard::Dataset& ds, const std::string& input, std::string id) {
  if (id.empty()) id = "#0";
  int64_t index = -1;
  if (id.size() > 1 && id[0] == '#') {
    try {
      index = std::stoll(id.substr(1));
    } catch (const std::exception&) {
      index = -1;
    }
    if (index < 0 || index >= ds.num_episodes())
      throw gala::StatusError(gala::invalid_argument(
          fmt::format("episode {} out of range (the input has {} episodes)", id, ds.num_episodes()),
          gala::ErrorContext{.path = input}));
  } else {
    index = ds.find(id);
    if (index < 0) throw gala::StatusError(gala::not_found(fmt::format("no episode '{}'", id), gala::ErrorContext{.path = input}));
  }
  return gala::value_or_throw(ds.episode(index));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Pictures of gala datasets: contact sheets, videos, pairs, one frame per embodiment", "gala-render"};
  app.require_subcommand(1);

  Common sheet_c, video_c, pair_c, grid_c;
  std::string sheet_episode, video_episode;
  gala::preview::SheetOptions sheet;
  gala::preview::VideoOptions video;
  auto* sheet_cmd = app.add_subcommand("sheet", "a PNG contact sheet of an episode's frames");
  add_common(sheet_cmd, &sheet_c, "PNG file to write");
  add_episode_options(sheet_cmd, &sheet_c, &sheet_episode);
  sheet_cmd->add_option("--frames", sheet.frames, "frames to show (default: --count evenly spaced)")->delimiter(',');
  sheet_cmd->add_option("--count", sheet.count, "frames when --frames is not given")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sheet_cmd->add_option("--columns", sheet.columns, "frames per row")->capture_default_str()->check(CLI::PositiveNumber);

  auto* video_cmd = app.add_subcommand("video", "an MP4 video of an episode, one video frame per episode frame");
  add_common(video_cmd, &video_c, "MP4 file to write");
  add_episode_options(video_cmd, &video_c, &video_episode);
  video_cmd->add_option("--fps", video.fps, "frames per second (0 = the episode's)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  video_cmd->add_option("--first", video.first, "first frame")->capture_default_str()->check(CLI::NonNegativeNumber);
  video_cmd->add_option("--last", video.last, "last frame, inclusive (-1 = the episode's last)")->capture_default_str();
  bool quiet = false;
  video_cmd->add_flag("-q,--quiet", quiet, "no progress lines");

  // the pair sampler's options, as gala-pairs takes them
  auto* pair_cmd = app.add_subcommand("pair", "a start-goal pair before and after normalisation and augmentation");
  add_common(pair_cmd, &pair_c, "PNG file to write");
  gala::pairs::SamplerOptions so;
  int64_t pair_index = 0;
  gala::tools::SamplerCli sampler_cli;
  pair_cmd->add_option("--index", pair_index, "global pair index (epoch * pairs_per_epoch + index)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  gala::tools::add_sampler_options(pair_cmd, &so, &sampler_cli);

  gala::preview::GridOptions grid;
  auto* grid_cmd = app.add_subcommand("grid", "a PNG grid of one frame per embodiment of a dataset");
  add_common(grid_cmd, &grid_c, "PNG file to write");
  grid_cmd->add_option("--columns", grid.columns, "cells per row (0 = about square)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  grid_cmd->add_option("--space", grid_c.space, "common or reference")
      ->check(CLI::IsMember({"common", "reference"}))
      ->capture_default_str();
  grid_cmd->add_option("--camera", grid_c.picture.camera, "camera stream beside the clouds (default: the first; none)");

  return gala::tools::run_tool(app, argc, argv, [&]() -> int {
    if (*sheet_cmd) {
      finish_common(&sheet_c);
      const auto ds = gala::value_or_throw(gala::shard::Dataset::open(sheet_c.dataset));
      const auto e = open_episode(ds, sheet_c.dataset, sheet_episode);
      sheet.picture = sheet_c.picture;
      const auto img = gala::value_or_throw(gala::preview::episode_sheet(e, sheet));
      gala::throw_if_error(gala::render::write_png(sheet_c.output, img));
      gala::log::info("wrote a {}x{} contact sheet of episode {} to {}", img.width, img.height, e.id(), sheet_c.output);
    } else if (*video_cmd) {
      finish_common(&video_c);
      const auto ds = gala::value_or_throw(gala::shard::Dataset::open(video_c.dataset));
      const auto e = open_episode(ds, video_c.dataset, video_episode);
      video.picture = video_c.picture;
      video.progress.quiet = quiet;
      const int n = gala::value_or_throw(gala::preview::episode_video(e, video_c.output, video));
      gala::log::info("wrote {} frames of episode {} to {}", n, e.id(), video_c.output);
    } else if (*pair_cmd) {
      finish_common(&pair_c);
      gala::tools::apply_sampler_cli(sampler_cli, &so);
      const auto ds = gala::value_or_throw(gala::shard::Dataset::open(pair_c.dataset));
      const auto sampler = gala::value_or_throw(gala::pairs::PairSampler::create(ds, so));
      const auto pic = gala::value_or_throw(gala::preview::pair_picture(sampler, pair_index, pair_c.picture));
      gala::throw_if_error(gala::render::write_png(pair_c.output, pic.image));
      gala::log::info("wrote pair {} (episode {}, frames {} and {}) to {}", pair_index,
                      sampler.episode_id(pic.info.spec.episode), pic.info.spec.start_frame, pic.info.spec.goal_frame,
                      pair_c.output);
    } else {
      finish_common(&grid_c);
      const auto ds = gala::value_or_throw(gala::shard::Dataset::open(grid_c.dataset));
      grid.picture = grid_c.picture;
      const auto g = gala::value_or_throw(gala::preview::dataset_grid(ds, grid));
      gala::throw_if_error(gala::render::write_png(grid_c.output, g.image));
      gala::log::info("wrote one frame of each of {} embodiments to {}", g.cells.size(), grid_c.output);
    }
    return 0;
  });
}
