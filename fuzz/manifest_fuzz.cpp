// Fuzzes manifest.json beside a valid shard: the dataset reader and gala-check's
// manifest checks. Seed: the manifest the writer made for that shard.
#include "check/check.h"
#include "fuzz_util.h"
#include "shard/reader.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::fuzz {

namespace {
std::filesystem::path dataset() { return scratch() / "ds"; }
}  // namespace

void init() {
  auto w = value_or_throw(shard::DatasetWriter::create(dataset().string()));
  const shard::SyntheticOptions so{.num_frames = 3, .num_points = 8};
  throw_if_error(w.add(shard::synthetic_gripper_episode("g", so)));
  throw_if_error(w.add(shard::synthetic_hand_episode("h", so)));
  value_or_throw(w.finish());
}

void write_seeds(const std::filesystem::path& dir) {
  init();
  write_seed(dir, "manifest.json", value_or_throw(read_file((dataset() / "manifest.json").string())));
}

void run_one(const uint8_t* data, size_t size) {
  write_scratch("ds/manifest.json", data, size);
  if (auto d = shard::Dataset::open(dataset().string()); d.is_ok())
    for (int64_t i = 0; i < d->num_episodes(); ++i) (void)d->episode(i);
  check::CheckOptions o;
  o.expected_points = 0;
  o.threads = 1;
  (void)check::check_path(dataset().string(), o);
}

}  // namespace gala::fuzz
