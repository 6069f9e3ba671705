// gala-make-example: writes the built-in example dataset (synthetic gripper and hand
// episodes with real geometry) into a folder, optionally with rendered camera images.
#include "io/camera_render.h"
#include "shard/synthetic.h"
#include "tool_main.h"

int main(int argc, char** argv) {
  CLI::App app{"Write the built-in example dataset of synthetic gripper and hand episodes", "gala-make-example"};
  std::string out, codec = "none", dtype = "f32";
  gala::shard::ExampleDatasetOptions o;
  double max_shard_mib = 256;
  bool images = false;
  gala::io::RenderOptions render;
  app.add_option("output", out, "output folder (created)")->required();
  app.add_option("--grippers", o.gripper_episodes, "gripper episodes")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--hands", o.hand_episodes, "two-hand human episodes")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--frames", o.episode.num_frames, "frames per episode")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--points", o.episode.num_points, "points per cloud")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", o.episode.seed, "base seed")->capture_default_str();
  auto* images_flag =
      app.add_flag("--images", images, "add a rendered camera stream (real JPEGs, camera synthetic_cam)");
  app.add_option("--image-size", render.width, "rendered image width and height, pixels (with --images)")
      ->capture_default_str()
      ->check(CLI::Range(8, 4096))
      ->needs(images_flag);
  app.add_option("--codec", codec, "block compression")->check(CLI::IsMember({"none", "zstd"}))->capture_default_str();
  app.add_option("--points-dtype", dtype, "point storage type")
      ->check(CLI::IsMember({"f32", "f16"}))
      ->capture_default_str();
  app.add_option("--max-shard-mib", max_shard_mib, "shard size cap (MiB)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  return gala::tools::run_tool(app, argc, argv, [&] {
    o.writer.shard.codec = codec == "zstd" ? gala::shard::Codec::kZstd : gala::shard::Codec::kNone;
    o.writer.shard.points_dtype = dtype == "f16" ? gala::shard::DType::kF16 : gala::shard::DType::kF32;
    o.writer.shard.max_shard_bytes = uint64_t(max_shard_mib * 1024 * 1024);
    o.writer.created_by = "gala-make-example";
    if (images) {
      render.height = render.width;
      o.prepare = [&](gala::shard::Episode& e) { return gala::io::add_rendered_camera(&e, render); };
    }
    const auto m = gala::value_or_throw(gala::shard::write_example_dataset(out, o));
    gala::log::info("wrote {} episodes ({} frames) in {} shards to {}", m.episodes.size(), m.total_frames(),
                    m.shards.size(), out);
    return 0;
  });
}
