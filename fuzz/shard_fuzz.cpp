// Fuzzes a shard file: the reader (open, every episode, a full copy) and gala-check's
// validators over the same bytes. Seeds: small v2 shards in every storage option, and the
// v1 fixtures (the reader keeps both layouts).
#include "check/check.h"
#include "fuzz_util.h"
#include "shard/reader.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::fuzz {

void init() {}

void write_seeds(const std::filesystem::path& dir) {
  int k = 0;
  for (const auto codec : {shard::Codec::kNone, shard::Codec::kZstd})
    for (const auto dtype : {shard::DType::kF32, shard::DType::kF16}) {
      const auto out = scratch() / ("seed-ds-" + std::to_string(k));
      shard::DatasetWriteOptions o;
      o.shard.codec = codec;
      o.shard.points_dtype = dtype;
      auto w = value_or_throw(shard::DatasetWriter::create(out.string(), o));
      const shard::SyntheticOptions so{
          .seed = uint64_t(k + 1), .num_frames = 3, .num_points = 8, .with_images = k == 0};
      throw_if_error(w.add(shard::synthetic_gripper_episode("g", so)));
      throw_if_error(w.add(shard::synthetic_hand_episode("h", so)));
      value_or_throw(w.finish());
      write_seed(dir, "shard-" + std::to_string(k) + ".gshard",
                 value_or_throw(read_file((out / "shard-00000.gshard").string())));
      ++k;
    }
  for (const char* v1 : {"raw-f32-images.gshard", "zstd-f16.gshard"})
    write_seed(dir, std::string("v1-") + v1,
               value_or_throw(read_file(std::string(GALA_SOURCE_DIR) + "/tests/fixtures/shard-v1/" + v1)));
}

void run_one(const uint8_t* data, size_t size) {
  const std::string path = write_scratch("input.gshard", data, size);
  if (auto r = shard::ShardReader::open(path); r.is_ok())
    for (int i = 0; i < r->num_episodes(); ++i)
      if (auto e = r->episode(i); e.is_ok()) (void)e->to_episode();
  check::CheckOptions o;
  o.expected_points = 0;
  o.threads = 1;
  (void)check::check_path(path, o);
}

}  // namespace gala::fuzz
