// The pair sampler's command-line options (seed, interval, normalisation, augmentation,
// reversal, duplication), shared by gala-pairs and gala-render pair so that both draw the
// same pairs from the same flags.
#pragma once

#include <CLI/CLI.hpp>
#include <Eigen/Core>

#include <numbers>
#include <string>

#include "pairs/sampler.h"

namespace gala::tools {

/// Flags that are not SamplerOptions fields as they stand (names, degrees, negations).
struct SamplerCli {
  std::string unit = "frames", normalization = "per_hand";
  double rotation_deg = 30, translation = 0.1;
  bool no_augment = false, no_duplicate = false;
};

/// Adds the sampler's options to `app`, writing into `o` and `c`.
inline void add_sampler_options(CLI::App* app, pairs::SamplerOptions* o, SamplerCli* c) {
  app->add_option("--seed", o->seed, "seed")->capture_default_str();
  app->add_option("--unit", c->unit, "interval unit")->check(CLI::IsMember({"frames", "seconds"}))->capture_default_str();
  app->add_option("--min", o->interval.min, "shortest interval")->capture_default_str();
  app->add_option("--max", o->interval.max, "longest interval")->capture_default_str();
  app->add_option("--normalization", c->normalization, "clouds sharing a centre and scale")
      ->check(CLI::IsMember({"per_hand", "both_hands"}))
      ->capture_default_str();
  app->add_flag("--no-augment", c->no_augment, "no pair-consistent augmentation");
  app->add_option("--scale-min", o->augment_ranges.scale_min, "augmentation scale range")->capture_default_str();
  app->add_option("--scale-max", o->augment_ranges.scale_max, "augmentation scale range")->capture_default_str();
  app->add_option("--max-rotation-deg", c->rotation_deg, "augmentation rotation bound, degrees (180 = uniform on SO(3))")
      ->capture_default_str();
  app->add_option("--translation", c->translation, "augmentation translation bound per axis (normalised units)")
      ->capture_default_str();
  app->add_option("--reverse-probability", o->reverse_probability, "share of reversed pairs")->capture_default_str();
  app->add_flag("--no-duplicate", c->no_duplicate, "leave the missing arm of single-arm episodes empty");
}

/// Writes the parsed flags of `c` into `o` (after parsing).
inline void apply_sampler_cli(const SamplerCli& c, pairs::SamplerOptions* o) {
  o->interval.unit = c.unit == "seconds" ? pairs::IntervalUnit::kSeconds : pairs::IntervalUnit::kFrames;
  o->normalization =
      c.normalization == "both_hands" ? pairs::NormalizationScope::kBothHands : pairs::NormalizationScope::kPerHand;
  o->augment = !c.no_augment;
  o->duplicate_single_arm = !c.no_duplicate;
  o->augment_ranges.max_rotation_rad = c.rotation_deg * std::numbers::pi / 180;
  o->augment_ranges.translation_max = Eigen::Vector3d::Constant(c.translation);
}

}  // namespace gala::tools
