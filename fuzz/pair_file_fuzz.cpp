// Fuzzes pair files (.gpairs) and latent-code sidecars (.glc): the first byte picks the
// reader. Seeds: files the library writes from a small dataset, with and without images.
#include "fuzz_util.h"
#include "pairs/latent_codes.h"
#include "pairs/pair_file.h"
#include "pairs/sampler.h"
#include "shard/reader.h"
#include "shard/synthetic.h"
#include "shard/writer.h"

namespace gala::fuzz {

void init() {}

void write_seeds(const std::filesystem::path& dir) {
  const auto ds = scratch() / "seed-ds";
  auto w = value_or_throw(shard::DatasetWriter::create(ds.string()));
  const shard::SyntheticOptions so{.num_frames = 6, .num_points = 16};
  throw_if_error(w.add(shard::synthetic_gripper_episode("g", so)));
  throw_if_error(w.add(shard::synthetic_hand_episode("h", so)));
  value_or_throw(w.finish());
  const auto dataset = value_or_throw(shard::Dataset::open(ds.string()));
  const auto sampler = value_or_throw(pairs::PairSampler::create(dataset, {.num_points = 8}));
  const std::string pf = (scratch() / "seed.gpairs").string();
  throw_if_error(pairs::write_pair_file(pf, value_or_throw(pairs::sample_pair_set(sampler, 0, 3))));
  write_seed(dir, "pairs.gpairs", "P" + value_or_throw(read_file(pf)));
  pairs::LatentCodes codes;
  codes.codes_per_frame = 2;
  codes.codebook_size = 4;
  codes.horizon = 2;
  const size_t e = codes.add_episode("g", 4);
  for (int f = 0; f < 2; ++f)
    for (int k = 0; k < 2; ++k) codes.at(e, f)[k] = (f + k) % 4;
  codes.description = {{"branch", "geometric"}, {"codebook", {{0.0, 1.0}, {1.0, 0.0}, {0.5, 0.5}, {-1.0, 0.0}}}};
  const std::string lc = (scratch() / "seed.glc").string();
  throw_if_error(pairs::write_latent_codes(lc, codes));
  write_seed(dir, "codes.glc", "L" + value_or_throw(read_file(lc)));
}

void run_one(const uint8_t* data, size_t size) {
  if (size == 0) return;
  if (data[0] == 'P') {
    (void)pairs::read_pair_file(write_scratch("input.gpairs", data + 1, size - 1));
  } else {
    (void)pairs::read_latent_codes(write_scratch("input.glc", data + 1, size - 1));
  }
}

}  // namespace gala::fuzz
