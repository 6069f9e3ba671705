// gala-check: validates a dataset (manifest, folder or shards) and reports every finding.
#include <filesystem>
#include <iostream>

#include "check/check.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Validate gala shards and their manifest; exit 0 clean, 1 findings, 2 usage", "gala-check"};
  std::vector<std::string> inputs;
  bool json = false, strict = false, quiet = false, no_checksums = false, structure_only = false;
  gala::check::CheckOptions options;
  app.add_option("inputs", inputs, "dataset folder, manifest.json, or .gshard files")->required();
  app.add_flag("--json", json, "print the report as JSON on stdout");
  app.add_flag("--strict", strict, "warnings count as findings (exit 1)");
  app.add_flag("--no-checksums", no_checksums, "skip checksum verification (faster, finds less)");
  app.add_flag("--structure-only", structure_only, "skip content checks (NaN, bounds, timestamps, ...)");
  app.add_option("--points", options.expected_points, "expected points per cloud (0: any)")->capture_default_str();
  app.add_option("--bound-human", options.bounds.human_hand_m,
                 "max distance of a point from the wrist, human hands (m)")
      ->capture_default_str();
  app.add_option("--bound-dexterous", options.bounds.dexterous_hand_m, "the same for dexterous hands (m)")
      ->capture_default_str();
  app.add_option("--bound-gripper", options.bounds.gripper_m, "the same for grippers (m)")->capture_default_str();
  app.add_option("-j,--threads", options.threads, "shards checked in parallel (0: all cores)");
  app.add_flag("-q,--quiet", quiet, "no progress output");
  return gala::tools::run_tool(app, argc, argv, [&] {
    for (const auto& p : inputs) {
      if (!std::filesystem::exists(p)) {
        gala::log::error("no such file or folder '{}'", p);
        return 2;
      }
    }
    options.verify_checksums = !no_checksums;
    options.content = !structure_only;
    options.progress.quiet = quiet || json;
    gala::check::CheckReport report;
    if (inputs.size() == 1) {
      report = gala::check::check_path(inputs[0], options);
    } else {
      for (const auto& p : inputs) {
        if (std::filesystem::path(p).extension() != ".gshard") {
          gala::log::error("with several inputs every one must be a .gshard file, got '{}'", p);
          return 2;
        }
      }
      report = gala::check::check_shards(inputs, nullptr, "", options);
    }
    if (json)
      std::cout << report.to_json().dump(1) << "\n";
    else
      std::cout << report.to_text();
    return report.errors() > 0 || (strict && report.warnings() > 0) ? 1 : 0;
  });
}
