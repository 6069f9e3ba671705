// gala-pairs: writes a fixed set of start–goal pairs (for evaluation), optionally with
// their camera frames, to a checked pair file (docs/formats/pairs.md); the work is gala::pairs.

#include "core/hash.h"
#include "pairs/pair_file.h"
#include "sampler_cli.h"
#include "shard/reader.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Write a fixed set of normalised, augmented start-goal pairs to a pair file", "gala-pairs"};
  std::string dataset, output;
  gala::pairs::SamplerOptions o;
  gala::tools::SamplerCli sampler_cli;
  int64_t count = 256, first = 0;
  app.add_option("dataset", dataset, "dataset folder, manifest or shard")->required();
  app.add_option("output", output, "pair file to write")->required();
  app.add_option("--count", count, "pairs")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--first", first, "first global pair index (epoch · pairs_per_epoch + index)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--points", o.num_points, "points per cloud (0 = all stored)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  gala::tools::add_sampler_options(&app, &o, &sampler_cli);
  auto* camera = app.add_option("--camera", o.camera,
                                "camera stream whose start and goal frames each pair carries (version-2 file)");
  app.add_option("--image-size", o.image_size, "side of the stored images, pixels (with --camera)")
      ->capture_default_str()
      ->check(CLI::Range(1, gala::pairs::kPairFileMaxImageSize))
      ->needs(camera);
  return gala::tools::run_tool(app, argc, argv, [&] {
    gala::tools::apply_sampler_cli(sampler_cli, &o);
    const auto ds = gala::value_or_throw(gala::shard::Dataset::open(dataset));
    const auto sampler = gala::value_or_throw(gala::pairs::PairSampler::create(ds, o));
    auto set = gala::value_or_throw(gala::pairs::sample_pair_set(sampler, first, count));
    if (ds.manifest())
      set.description["dataset_manifest_hash"] = gala::hex64(gala::xxh64(ds.manifest()->to_json().dump()));
    set.description["created_by"] = "gala-pairs";
    gala::throw_if_error(gala::pairs::write_pair_file(output, set));
    if (sampler.image_size() > 0) {
      int64_t with_images = 0;
      for (const auto& p : set.pairs.info) with_images += p.image_valid;
      gala::log::info("wrote {} pairs of {} points per cloud and {}x{} images from camera {} ({} with images) to {}",
                      count, sampler.num_points(), sampler.image_size(), sampler.image_size(), o.camera, with_images,
                      output);
    } else {
      gala::log::info("wrote {} pairs of {} points per cloud to {}", count, sampler.num_points(), output);
    }
    return 0;
  });
}
