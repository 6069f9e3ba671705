// gala-encode: writes a trained model's geometric (and visual) latent codes per episode
// and start frame into sidecars next to the shards (docs/formats/latent-codes.md).
#include "tool_main.h"
#include "train/trainer.h"

int main(int argc, char** argv) {
  CLI::App app{"Write the latent codes of a trained model for every start frame of a dataset", "gala-encode"};
  std::string checkpoint, dataset;
  gala::train::EncodeOptions o;
  app.add_option("checkpoint", checkpoint, "checkpoint written by gala-train")->required();
  app.add_option("dataset", dataset, "dataset folder, manifest or shard")->required();
  app.add_option("--horizon", o.horizon, "frames from start to goal")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("-o,--output", o.output,
                 "geometric sidecar path (default <dataset>/latent-codes-h<H>.glc; with --annotations <dataset>/<stem>.glf); visual ones go to <path minus "
                 ".glc/.glf>.visual.glc/.glf");
  app.add_option("--batch", o.batch_size, "pairs per forward pass")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--threads", o.threads, "torch threads")->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--camera", o.camera, "camera stream for the visual branch (default: the training configuration's)");
  app.add_option("--annotations", o.annotations,
                 "annotated transitions (JSON Lines): encode exactly these pairs, any span, into feature files (.glf)");
  app.add_flag("-q,--quiet", o.quiet, "no progress");
  return gala::tools::run_tool(app, argc, argv, [&] {
    gala::train::tune_allocator_for_training();
    const auto paths = gala::value_or_throw(o.annotations.empty()
                                                ? gala::train::encode_dataset(checkpoint, dataset, o)
                                                : gala::train::encode_transitions(checkpoint, dataset, o));
    if (!o.quiet)
      for (const auto& p : paths) gala::log::info("wrote {}", p);
    return 0;
  });
}
