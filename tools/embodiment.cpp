// gala-embodiment: looks at an embodiment before any data is converted: prints its link
// tree, joints, rules, frames and cloud, renders its clouds, checks its axes; the work is
// gala::embodiment (describe.h, render.h).
#include <fmt/format.h>

#include <cstdio>

#include "embodiment/describe.h"
#include "embodiment/render.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Describe, render and check an embodiment spec (embodiment.yaml or its folder)", "gala-embodiment"};
  std::string spec, render_dir, model_dir;
  bool json = false, check = false, describe = false, no_cache = false;
  gala::embodiment::RenderOptions render_options;
  app.add_option("spec", spec, "embodiment.yaml or the folder holding it")->required();
  app.add_flag("--json", json, "print JSON instead of text (one object: embodiment, check, render)");
  app.add_option("--render", render_dir,
                 "write <name>-<side>-<pose>.png views of the cloud at the zero, mid and limit poses into this folder");
  app.add_option("--panel", render_options.panel_px, "side of each of the three views, pixels (--render)")
      ->capture_default_str()
      ->check(CLI::Range(64, 4096));
  app.add_flag("--check", check, "check the axes rule of docs/frames.md on every side; exit 1 when it fails");
  app.add_flag("--describe", describe, "print the description also with --check or --render");
  app.add_flag("--no-cache", no_cache, "neither read nor write the start-up cache");
  app.add_option("--model-dir", model_dir,
                 "folder against which the spec's relative `model` and `mesh_search_path` resolve (default: the spec's folder)");
  return gala::tools::run_tool(app, argc, argv, [&] {
    namespace ge = gala::embodiment;
    ge::LoadOptions load;
    load.cache = !no_cache;
    load.model_dir = model_dir;
    const auto e = gala::value_or_throw(ge::Embodiment::load(spec, load));
    const bool print_description = describe || (!check && render_dir.empty());
    nlohmann::json out = nlohmann::json::object();
    std::string text;

    if (print_description) {
      const ge::EmbodimentDescription d = ge::describe(*e);
      if (json)
        out["embodiment"] = ge::to_json(d);
      else
        text += ge::format_description(d);
    }

    if (!render_dir.empty()) {
      const auto files = gala::value_or_throw(ge::render_embodiment(*e, render_dir, render_options));
      nlohmann::json list = nlohmann::json::array();
      if (!text.empty()) text += "\n";
      for (const auto& f : files) {
        const auto& l = f.layout;
        list.push_back({{"path", f.path.string()},
                        {"side", gala::to_string(f.side)},
                        {"pose", ge::to_string(f.pose)},
                        {"width", l.width()},
                        {"height", l.height()},
                        {"px_per_m", l.px_per_m},
                        {"scale_bar_m", l.scale_bar_m},
                        {"center", {l.center.x(), l.center.y(), l.center.z()}}});
        text += fmt::format("wrote {} ({}x{} px, {} side, {} pose, {:.1f} px/m, scale bar {:g} m)\n", f.path.string(),
                            l.width(), l.height(), gala::to_string(f.side), ge::to_string(f.pose), l.px_per_m,
                            l.scale_bar_m);
      }
      out["render"] = list;
    }

    int code = 0;
    if (check) {
      nlohmann::json reports = nlohmann::json::array();
      std::vector<std::string> failures;
      for (gala::Side s : {gala::Side::kLeft, gala::Side::kRight}) {
        if (!e->has_side(s)) continue;
        const ge::AxesReport r = gala::value_or_throw(ge::check_axes(*e, s));
        reports.push_back(ge::to_json(r));
        if (!text.empty()) text += "\n";
        text += ge::format_axes_report(r);
        if (const ge::AxisFinding* f = r.first_failure())
          failures.push_back(fmt::format("{} (angle {:.1f}°), side {}", f->axis, f->angle_deg, gala::to_string(s)));
      }
      out["check"] = {{"ok", failures.empty()}, {"sides", reports}};
      if (!failures.empty()) code = 1;
      if (json)
        std::printf("%s\n", out.dump(2).c_str());
      else
        std::fputs(text.c_str(), stdout);
      std::fflush(stdout);
      for (const auto& f : failures)
        gala::log::error("axes check failed on {}, {}", f, e->spec().spec_path.string());
      return code;
    }
    if (json)
      std::printf("%s\n", out.dump(2).c_str());
    else
      std::fputs(text.c_str(), stdout);
    return code;
  });
}
