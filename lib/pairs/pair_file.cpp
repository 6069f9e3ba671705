// Pair-set file writer and reader (layout in docs/formats/pairs.md).
#include "core/bytes.h"
#include "pairs/pair_file.h"

#include <cstdint>
#include <cstring>
#include <numbers>

#include "core/file.h"
#include "core/hash.h"

namespace gala::pairs {
namespace {

uint64_t align64(uint64_t n) { return (n + 63) / 64 * 64; }

void put_sim(std::string* b, size_t at, const geometry::Sim3& m) {
  put_le<double>(b, at, m.scale);
  for (int k = 0; k < 9; ++k) put_le<double>(b, at + 8 * (1 + k), m.rotation(k / 3, k % 3));
  for (int k = 0; k < 3; ++k) put_le<double>(b, at + 8 * (10 + k), m.translation[k]);
}
geometry::Sim3 get_sim(const unsigned char* p, size_t at) {
  geometry::Sim3 m;
  m.scale = get_le<double>(p, at);
  for (int k = 0; k < 9; ++k) m.rotation(k / 3, k % 3) = get_le<double>(p, at + 8 * (1 + k));
  for (int k = 0; k < 3; ++k) m.translation[k] = get_le<double>(p, at + 8 * (10 + k));
  return m;
}

}  // namespace

nlohmann::json options_to_json(const SamplerOptions& o) {
  nlohmann::json j;
  j["seed"] = o.seed;
  j["interval"] = {{"unit", o.interval.unit == IntervalUnit::kFrames ? "frames" : "seconds"},
                   {"min", o.interval.min},
                   {"max", o.interval.max}};
  j["num_points"] = o.num_points;
  j["normalization"] = o.normalization == NormalizationScope::kPerHand ? "per_hand" : "both_hands";
  j["centre"] = o.normalize.centre == geometry::PairCentre::kCentroid ? "centroid" : "bounding_box";
  const auto& r = o.augment_ranges;
  j["augment"] = {{"enabled", o.augment},
                  {"scale", {r.scale_min, r.scale_max}},
                  {"max_rotation_deg", r.max_rotation_rad * 180.0 / std::numbers::pi},
                  {"translation", {r.translation_max[0], r.translation_max[1], r.translation_max[2]}},
                  {"shared", o.shared_augmentation}};
  j["reverse_probability"] = o.reverse_probability;
  j["duplicate_single_arm"] = o.duplicate_single_arm;
  j["pairs_per_epoch"] = o.pairs_per_epoch;
  if (!o.camera.empty()) {
    j["camera"] = o.camera;
    j["image_size"] = o.image_size;
  }
  return j;
}

Result<PairSet> sample_pair_set(const PairSampler& sampler, int64_t first, int64_t count) {
  PairSet set;
  for (int64_t e = 0; e < sampler.num_episodes(); ++e) set.episode_ids.push_back(sampler.episode_id(e));
  set.description["sampler"] = options_to_json(sampler.options());
  set.description["first_pair"] = first;
  sampler.prepare_batch(int(count), &set.pairs);
  GALA_RETURN_IF_ERROR(sampler.make_batch(first, int(count), &set.pairs));
  return set;
}

Status write_pair_file(const std::string& path, const PairSet& set) {
  const PairBatch& b = set.pairs;
  const auto bad = [&](const std::string& what) {
    return invalid_argument(what, ErrorContext{.path = path, .field = "pairs"});
  };
  if (b.size < 0 || b.num_points < 1 || b.image_size < 0) return bad("pair batch has a negative size or no points");
  if (b.image_size > kPairFileMaxImageSize)
    return bad("image size " + std::to_string(b.image_size) + " exceeds " + std::to_string(kPairFileMaxImageSize));
  const size_t cloud = size_t(b.num_points) * 3;
  const size_t image = b.image_bytes();
  if (b.start.size() != size_t(b.size) * 2 * cloud || b.goal.size() != b.start.size() ||
      b.start_image.size() != size_t(b.size) * image || b.goal_image.size() != b.start_image.size() ||
      b.info.size() != size_t(b.size))
    return bad("pair batch arrays do not match its size, points and image size");
  const uint64_t rec = pair_record_size(uint64_t(b.num_points), uint64_t(b.image_size));
  if (rec > UINT32_MAX) return bad("a record of " + std::to_string(rec) + " bytes does not fit the u32 record size");
  // version 1 without images keeps every file written before images byte for byte
  const uint16_t version = b.image_size > 0 ? kPairFileImageVersion : kPairFileVersion;
  nlohmann::json j = {
      {"format", "gala-pairs"}, {"version", version}, {"episodes", set.episode_ids}, {"description", set.description}};
  const std::string js = j.dump();
  const uint64_t records_at = kPairHeaderSize + align64(js.size());
  std::string out(records_at + rec * uint64_t(b.size), '\0');
  std::memcpy(out.data() + kPairHeaderSize, js.data(), js.size());
  const size_t images_at = kPairRecordHead + 4 * cloud * 4;
  for (int i = 0; i < b.size; ++i) {
    const size_t at = records_at + rec * size_t(i);
    const PairInfo& p = b.info[size_t(i)];
    put_le<uint32_t>(&out, at, uint32_t(p.spec.episode));
    put_le<int32_t>(&out, at + 4, p.spec.start_frame);
    put_le<int32_t>(&out, at + 8, p.spec.goal_frame);
    put_le<uint8_t>(&out, at + 12, p.spec.reversed);
    put_le<uint8_t>(&out, at + 13, p.valid[0]);
    put_le<uint8_t>(&out, at + 14, p.valid[1]);
    put_le<uint8_t>(&out, at + 15, p.duplicated[0]);
    put_le<uint8_t>(&out, at + 16, p.duplicated[1]);
    if (image > 0) put_le<uint8_t>(&out, at + 17, p.image_valid ? 1 : 0);
    put_le<uint64_t>(&out, at + 24, p.language_hash);
    for (int s = 0; s < 2; ++s) put_sim(&out, at + 32 + 104 * s, p.normalization[s]);
    for (int s = 0; s < 2; ++s) put_sim(&out, at + 240 + 104 * s, p.augmentation[s]);
    std::memcpy(out.data() + at + kPairRecordHead, b.start_pair(i).data(), 2 * cloud * 4);
    std::memcpy(out.data() + at + kPairRecordHead + 2 * cloud * 4, b.goal_pair(i).data(), 2 * cloud * 4);
    if (image > 0) {
      std::memcpy(out.data() + at + images_at, b.start_image_at(i), image);
      std::memcpy(out.data() + at + images_at + image, b.goal_image_at(i), image);
    }
  }
  std::memcpy(out.data(), kPairFileMagic, 8);
  put_le<uint16_t>(&out, 8, version);
  put_le<uint32_t>(&out, 12, kPairHeaderSize);
  put_le<uint32_t>(&out, 16, uint32_t(b.num_points));
  put_le<uint32_t>(&out, 20, uint32_t(rec));
  put_le<uint64_t>(&out, 24, uint64_t(b.size));
  put_le<uint64_t>(&out, 32, js.size());
  put_le<uint64_t>(&out, 40, xxh64(out.data() + kPairHeaderSize, out.size() - kPairHeaderSize));
  put_le<uint32_t>(&out, 48, uint32_t(b.image_size));  // zero (reserved) in version 1
  put_le<uint64_t>(&out, 56, xxh64(out.data(), 56));
  return write_file_atomic(path, out);
}

Result<PairSet> read_pair_file(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(const std::string bytes, read_file(path));
  const auto fail = [&](const std::string& field, const std::string& what) {
    return data_loss(what, ErrorContext{.path = path, .field = field});
  };
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < kPairHeaderSize) return fail("header", "file is shorter than the 64-byte header");
  if (std::memcmp(p, kPairFileMagic, 8) != 0) return fail("header.magic", "not a gala pair file (bad magic)");
  if (get_le<uint64_t>(p, 56) != xxh64(p, 56)) return fail("header.checksum", "header checksum mismatch");
  const uint16_t version = get_le<uint16_t>(p, 8);
  if (version < kPairFileVersion || version > kPairFileImageVersion)
    return fail("header.version",
                "unsupported pair file version " + std::to_string(version) + " (this build reads 1 and 2)");
  if (get_le<uint32_t>(p, 12) != kPairHeaderSize) return fail("header.header_size", "header size is not 64");
  const uint32_t n = get_le<uint32_t>(p, 16);
  const uint32_t rec = get_le<uint32_t>(p, 20);
  const uint64_t count = get_le<uint64_t>(p, 24);
  const uint64_t js = get_le<uint64_t>(p, 32);
  const uint32_t side = get_le<uint32_t>(p, 48);
  if (version == kPairFileVersion && side != 0)
    return fail("header.image_size", "version 1 holds no images but the image size is " + std::to_string(side));
  if (version == kPairFileImageVersion && side == 0)
    return fail("header.image_size", "version 2 holds images but the image size is 0");
  if (side > uint32_t(kPairFileMaxImageSize))
    return fail("header.image_size",
                "image size " + std::to_string(side) + " exceeds " + std::to_string(kPairFileMaxImageSize));
  if (get_le<uint32_t>(p, 52) != 0) return fail("header.reserved", "reserved header bytes 52-55 are not zero");
  if (n == 0 || rec != pair_record_size(n, side))
    return fail("header.record_size", "record size " + std::to_string(rec) + " does not match " + std::to_string(n) +
                                          " points per cloud and image size " + std::to_string(side));
  const uint64_t records_at = kPairHeaderSize + align64(js);
  if (js > bytes.size() || records_at > bytes.size() || (bytes.size() - records_at) % rec != 0 ||
      (bytes.size() - records_at) / rec != count)
    return fail("header.num_pairs", "file size " + std::to_string(bytes.size()) + " does not match the header");
  if (get_le<uint64_t>(p, 40) != xxh64(p + kPairHeaderSize, bytes.size() - kPairHeaderSize))
    return fail("payload_checksum", "payload checksum mismatch");
  PairSet set;
  nlohmann::json j = nlohmann::json::parse(bytes.substr(kPairHeaderSize, js), nullptr, false);
  if (j.is_discarded() || !j.contains("episodes")) return fail("description", "description is not valid JSON");
  set.episode_ids = j["episodes"].get<std::vector<std::string>>();
  set.description = j.value("description", nlohmann::json::object());
  PairBatch& b = set.pairs;
  b.resize(int(count), int(n), int(side));
  const size_t cloud = size_t(n) * 3;
  const size_t image = b.image_bytes();
  const size_t images_at = kPairRecordHead + 4 * cloud * 4;
  for (uint64_t i = 0; i < count; ++i) {
    const size_t at = records_at + size_t(rec) * i;
    PairInfo& q = b.info[i];
    q.spec.episode = get_le<uint32_t>(p, at);
    q.spec.start_frame = get_le<int32_t>(p, at + 4);
    q.spec.goal_frame = get_le<int32_t>(p, at + 8);
    q.spec.reversed = get_le<uint8_t>(p, at + 12) != 0;
    q.valid[0] = get_le<uint8_t>(p, at + 13);
    q.valid[1] = get_le<uint8_t>(p, at + 14);
    q.duplicated[0] = get_le<uint8_t>(p, at + 15);
    q.duplicated[1] = get_le<uint8_t>(p, at + 16);
    q.language_hash = get_le<uint64_t>(p, at + 24);
    if (image > 0) {
      q.image_valid = get_le<uint8_t>(p, at + 17);
      if (q.image_valid > 1)
        return fail("record.image_valid",
                    "pair " + std::to_string(i) + " has image_valid " + std::to_string(q.image_valid) + " (0 or 1)");
    }
    if (q.spec.episode >= int64_t(set.episode_ids.size()))
      return fail("record.episode", "pair " + std::to_string(i) + " names episode ordinal " +
                                        std::to_string(q.spec.episode) + " beyond the episode list");
    for (int s = 0; s < 2; ++s) q.normalization[s] = get_sim(p, at + 32 + 104 * s);
    for (int s = 0; s < 2; ++s) q.augmentation[s] = get_sim(p, at + 240 + 104 * s);
    std::memcpy(b.start_pair(int(i)).data(), p + at + kPairRecordHead, 2 * cloud * 4);
    std::memcpy(b.goal_pair(int(i)).data(), p + at + kPairRecordHead + 2 * cloud * 4, 2 * cloud * 4);
    if (image > 0) {
      std::memcpy(b.start_image_at(int(i)), p + at + images_at, image);
      std::memcpy(b.goal_image_at(int(i)), p + at + images_at + image, image);
    }
  }
  return set;
}

}  // namespace gala::pairs
