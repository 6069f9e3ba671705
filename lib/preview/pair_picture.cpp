// The pair picture: the sampler assembles the pair (its recorded transforms), the stored
// clouds are redrawn through them stage by stage.
#include "preview/pair_picture.h"

#include <fmt/format.h>

#include "render/canvas.h"
#include "render/palette.h"

namespace gala::preview {
namespace {

using render::Rgb;
constexpr Rgb kWhite = {255, 255, 255}, kInk = {30, 30, 30}, kBorder = {190, 190, 190};
constexpr int kTitlePx = 24, kHeaderPx = 18, kRowLabelPx = 64;

geometry::Sim3 stage_transform(const pairs::PairInfo& info, PairStage stage, Side side) {
  switch (stage) {
    case PairStage::kStored:
      return geometry::Sim3::identity();
    case PairStage::kNormalized:
      return info.normalization[index_of(side)];
    case PairStage::kAugmented:
      return info.total(side);
  }
  return {};
}

const char* stage_name(PairStage s) {
  switch (s) {
    case PairStage::kStored:
      return "stored (metres, common frame)";
    case PairStage::kNormalized:
      return "normalised: N";
    case PairStage::kAugmented:
      return "augmented: A o N";
  }
  return "?";
}

}  // namespace

Result<PairPicture> pair_picture(const pairs::PairSampler& sampler, int64_t global_index, const PictureOptions& options) {
  GALA_RETURN_IF_ERROR(check_picture_options(options));
  pairs::PairBatch batch;
  sampler.prepare_batch(1, &batch);
  GALA_RETURN_IF_ERROR(sampler.fill(global_index, &batch, 0));
  PairPicture out;
  out.info = batch.info[0];
  const pairs::PairInfo& info = out.info;
  GALA_ASSIGN_OR_RETURN(const auto episode, sampler.episode(info.spec.episode));
  const shard::EpisodeView& e = *episode;
  const int frames[2] = {info.spec.reversed ? info.spec.goal_frame : info.spec.start_frame,
                         info.spec.reversed ? info.spec.start_frame : info.spec.goal_frame};
  std::vector<Side> rows;
  for (const Side s : kSides)
    if (info.valid[index_of(s)]) rows.push_back(s);
  auto source = [&](Side s) { return info.duplicated[index_of(s)] ? opposite(s) : s; };

  // one viewport per stage over the stage's points of every panel
  const render::ViewAxes axes = options.view ? *options.view : render::view_from_angles(-60, 25);
  const int n = options.panel_px;
  render::Viewport stage_view[3];
  double stored_axis_m = options.axis_length_m;
  for (int st = 0; st < 3; ++st) {
    std::vector<Eigen::Vector3d> pts;
    for (const Side s : rows) {
      const geometry::Sim3 T = stage_transform(info, PairStage(st), s);
      pts.push_back(T.apply(Eigen::Vector3d::Zero()));
      for (const int f : frames) {
        const auto p = e.points(f, source(s));
        for (size_t i = 0; i + 2 < p.size(); i += 3) pts.push_back(T.apply(Eigen::Vector3d(p[i], p[i + 1], p[i + 2])));
      }
    }
    stage_view[st] = render::fit_viewport({0, 0, n, n}, axes, pts, 28, 1e-3);
    if (st == 0 && stored_axis_m <= 0) stored_axis_m = render::round_length(0.25 * n / stage_view[0].px_per_m);
  }

  const int width = kRowLabelPx + 6 * n, height = kTitlePx + kHeaderPx + int(std::max<size_t>(rows.size(), 1)) * n;
  out.image = render::Image(width, height, kWhite);
  render::Canvas canvas(&out.image);
  canvas.text(6, 7,
              fmt::format("pair {}: episode {}, start frame {}, goal frame {}{}", global_index,
                          sampler.episode_id(info.spec.episode),
                          info.spec.start_frame, info.spec.goal_frame, info.spec.reversed ? ", reversed" : ""),
              kInk, 10);
  canvas.line({0, kTitlePx - 1.0}, {width - 1.0, kTitlePx - 1.0}, kBorder);
  for (int st = 0; st < 3; ++st)
    canvas.text(kRowLabelPx + 2 * st * n + 6, kTitlePx + 4, stage_name(PairStage(st)), kInk);
  if (rows.empty()) canvas.text(kRowLabelPx + 6, kTitlePx + kHeaderPx + n / 2, "no branch carries a cloud", kInk);
  for (size_t r = 0; r < rows.size(); ++r) {
    const Side s = rows[r], src = source(s);
    const int y = kTitlePx + kHeaderPx + int(r) * n;
    canvas.text(6, y + n / 2 - 10, to_string(s), render::side_part_colour(s, 0), 11);
    if (info.duplicated[index_of(s)]) canvas.text(6, y + n / 2 + 6, fmt::format("copy of {}", to_string(src)), kInk);
    for (int st = 0; st < 3; ++st) {
      const geometry::Sim3 T = stage_transform(info, PairStage(st), s);
      const Eigen::Vector3d o = T.apply(Eigen::Vector3d::Zero());
      Eigen::Matrix3d L;
      for (int k = 0; k < 3; ++k) L.col(k) = T.apply(stored_axis_m * Eigen::Vector3d::Unit(k)) - o;
      for (int g = 0; g < 2; ++g) {
        render::Viewport v = stage_view[st];
        v.panel = {kRowLabelPx + (2 * st + g) * n, y, n, n};
        const auto p = e.points(frames[g], src);
        const auto parts = e.part_ids(frames[g], src);
        std::vector<float> xyz(p.size());
        std::vector<Rgb> colours(parts.size());
        for (size_t i = 0; i + 2 < p.size(); i += 3) {
          const Eigen::Vector3d q = T.apply(Eigen::Vector3d(p[i], p[i + 1], p[i + 2]));
          xyz[i] = float(q.x()), xyz[i + 1] = float(q.y()), xyz[i + 2] = float(q.z());
        }
        for (size_t i = 0; i < parts.size(); ++i) colours[i] = render::side_part_colour(s, parts[i]);
        render::draw_points(&out.image, v, xyz, colours, {.radius_px = options.point_radius_px});
        render::draw_axes(&out.image, v, o, L);
        render::Canvas(&out.image, v.panel)
            .text(v.panel.x + 6, v.panel.y + 6, fmt::format("{} (frame {})", g ? "goal" : "start", frames[g]), kInk);
        if (st == 0) {
          render::draw_scale_bar(&out.image, v, stored_axis_m, kInk);
        } else {  // normalised units
          const double bar = render::round_length(0.25 * n / v.px_per_m);
          render::draw_scale_bar(&out.image, v, bar, kInk, 9, fmt::format("{:g} units", bar));
        }
        const double x1 = v.panel.x + n - 1, y1 = v.panel.y + n - 1;
        canvas.line({x1, double(v.panel.y)}, {x1, y1}, g ? kBorder : Rgb{225, 225, 225});
        canvas.line({double(v.panel.x), y1}, {x1, y1}, kBorder);
        out.panels.push_back({PairStage(st), g == 1, s, frames[g], v});
      }
    }
  }
  return out;
}

}  // namespace gala::preview
