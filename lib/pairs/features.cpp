// Feature sidecar writer, reader and row index (layout in docs/formats/features.md).
#include "pairs/features.h"

#include <fmt/format.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <unordered_set>

#include "core/bytes.h"
#include "core/file.h"
#include "core/hash.h"

namespace gala::pairs {
namespace {

uint64_t align64(uint64_t n) { return (n + 63) / 64 * 64; }

// where the sections start, for `rows` keys of a description of `json_size` bytes
struct Sections {
  uint64_t episode = 0, start = 0, goal = 0, values = 0;
  Sections(uint64_t json_size, uint64_t rows) {
    episode = kFeaturesHeaderSize + align64(json_size);
    start = episode + align64(4 * rows);
    goal = start + align64(4 * rows);
    values = goal + align64(4 * rows);
  }
};

using Complaint = std::function<Status(const std::string& field, const std::string& what)>;

// the rules every table obeys, written or read; `bad` makes the error
Status check_table(const FeatureTable& t, const Complaint& bad) {
  if (t.dim < 1) return bad("dim", fmt::format("feature dimension {} is not positive", t.dim));
  if (t.values.size() != t.keys.size() * size_t(t.dim))
    return bad("values", fmt::format("{} values for {} rows of {}", t.values.size(), t.keys.size(), t.dim));
  std::unordered_set<std::string_view> ids;
  for (size_t i = 0; i < t.episodes.size(); ++i) {
    if (t.episodes[i].empty()) return bad("episodes", fmt::format("episode {} has an empty id", i));
    if (!ids.insert(t.episodes[i]).second)
      return bad("episodes", fmt::format("episode id '{}' is listed twice", t.episodes[i]));
  }
  const FeatureIndex index(t);
  for (size_t r = 0; r < t.keys.size(); ++r) {
    const FeatureKey& k = t.keys[r];
    if (k.episode < 0 || size_t(k.episode) >= t.episodes.size())
      return bad("keys.episode", fmt::format("row {} names episode ordinal {}, the file lists {} episodes", r,
                                             k.episode, t.episodes.size()));
    const std::string& id = t.episodes[size_t(k.episode)];
    if (k.start < 0)
      return bad("keys.start", fmt::format("row {} (episode '{}') has start frame {}", r, id, k.start));
    if (k.goal <= k.start)
      return bad("keys.goal", fmt::format("row {} (episode '{}') has goal frame {}, not after its start {}", r, id,
                                          k.goal, k.start));
    if (index.find(id, k.start, k.goal) != int64_t(r))
      return bad("keys", fmt::format("row {} repeats the key (episode '{}', start {}, goal {}) of row {}", r, id,
                                     k.start, k.goal, index.find(id, k.start, k.goal)));
    const float* v = t.values.data() + r * size_t(t.dim);
    for (int32_t d = 0; d < t.dim; ++d)
      if (!std::isfinite(v[d]))
        return bad("values", fmt::format("row {} (episode '{}', start {}, goal {}) has a non-finite value at {}", r,
                                         id, k.start, k.goal, d));
  }
  return Status::ok();
}

}  // namespace

size_t FeatureIndex::KeyHash::operator()(const FeatureKey& k) const {
  const int32_t v[3] = {k.episode, k.start, k.goal};
  return size_t(xxh64(v, sizeof v));
}

FeatureIndex::FeatureIndex(const FeatureTable& table) : table_(&table) {
  for (size_t i = 0; i < table.episodes.size(); ++i) episodes_.emplace(table.episodes[i], int32_t(i));
  rows_.reserve(table.keys.size());
  // the first row of a repeated key wins (a checked table has none)
  for (size_t r = 0; r < table.keys.size(); ++r) rows_.emplace(table.keys[r], int64_t(r));
}

int32_t FeatureIndex::episode(std::string_view id) const {
  const auto it = episodes_.find(std::string(id));
  return it == episodes_.end() ? -1 : it->second;
}

int64_t FeatureIndex::find(std::string_view id, int32_t start, int32_t goal) const {
  const int32_t e = episode(id);
  if (e < 0) return -1;
  const auto it = rows_.find(FeatureKey{e, start, goal});
  return it == rows_.end() ? -1 : it->second;
}

Status write_features(const std::string& path, const FeatureTable& t) {
  GALA_RETURN_IF_ERROR(check_table(t, [&](const std::string& field, const std::string& what) {
    return invalid_argument(what, ErrorContext{.path = path, .field = field});
  }));
  const nlohmann::json j = {{"format", "gala-features"},
                            {"version", kFeaturesVersion},
                            {"episodes", t.episodes},
                            {"description", t.description}};
  const std::string js = j.dump();
  const uint64_t rows = t.keys.size();
  const Sections at(js.size(), rows);
  std::string out(at.values + t.values.size() * 4, '\0');
  std::memcpy(out.data() + kFeaturesHeaderSize, js.data(), js.size());
  for (uint64_t r = 0; r < rows; ++r) {
    put_le<int32_t>(&out, at.episode + 4 * r, t.keys[r].episode);
    put_le<int32_t>(&out, at.start + 4 * r, t.keys[r].start);
    put_le<int32_t>(&out, at.goal + 4 * r, t.keys[r].goal);
  }
  if (!t.values.empty()) std::memcpy(out.data() + at.values, t.values.data(), t.values.size() * 4);
  std::memcpy(out.data(), kFeaturesMagic, 8);
  put_le<uint16_t>(&out, 8, kFeaturesVersion);
  put_le<uint32_t>(&out, 12, kFeaturesHeaderSize);
  put_le<uint32_t>(&out, 16, uint32_t(t.dim));
  put_le<uint32_t>(&out, 20, uint32_t(t.episodes.size()));
  put_le<uint64_t>(&out, 24, rows);
  put_le<uint64_t>(&out, 32, js.size());
  put_le<uint64_t>(&out, 40, xxh64(out.data() + kFeaturesHeaderSize, out.size() - kFeaturesHeaderSize));
  put_le<uint64_t>(&out, 56, xxh64(out.data(), 56));
  return write_file_atomic(path, out);
}

Result<FeatureTable> read_features(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(const std::string bytes, read_file(path));
  const auto fail = [&](const std::string& field, const std::string& what) {
    return data_loss(what, ErrorContext{.path = path, .field = field});
  };
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const uint64_t size = bytes.size();
  if (size < kFeaturesHeaderSize)
    return fail("header", fmt::format("file is {} bytes, shorter than the 64-byte header (truncated?)", size));
  if (std::memcmp(p, kFeaturesMagic, 8) != 0) return fail("header.magic", "not a gala feature file (bad magic)");
  if (get_le<uint64_t>(p, 56) != xxh64(p, 56)) return fail("header.checksum", "header checksum mismatch");
  const uint16_t version = get_le<uint16_t>(p, 8);
  if (version != kFeaturesVersion)
    return fail("header.version",
                fmt::format("unsupported feature file version {} (this build reads {})", version, kFeaturesVersion));
  if (get_le<uint32_t>(p, 12) != kFeaturesHeaderSize) return fail("header.header_size", "header size is not 64");
  if (get_le<uint16_t>(p, 10) != 0 || get_le<uint64_t>(p, 48) != 0)
    return fail("header.reserved", "reserved header bytes (10-11, 48-55) are not zero");
  const uint32_t dim = get_le<uint32_t>(p, 16);
  const uint32_t num_episodes = get_le<uint32_t>(p, 20);
  const uint64_t rows = get_le<uint64_t>(p, 24);
  const uint64_t js = get_le<uint64_t>(p, 32);
  if (dim < 1 || dim > uint32_t(INT32_MAX)) return fail("header.dim", fmt::format("feature dimension {} is not positive", dim));
  // sizes from an untrusted header: bound them by the file before multiplying
  if (js > size || rows > size / 4 || (rows > 0 && uint64_t(dim) > size / 4 / rows))
    return fail("header.rows", fmt::format("file size {} is too small for {} rows of {} values and a {}-byte "
                                           "description (truncated?)",
                                           size, rows, dim, js));
  const Sections at(js, rows);
  const uint64_t expect = at.values + rows * uint64_t(dim) * 4;
  if (expect != size)
    return fail("header.rows", fmt::format("file size {} does not match the header ({} bytes for {} rows of {} "
                                           "values{})",
                                           size, expect, rows, dim, size < expect ? ", truncated?" : ""));
  if (get_le<uint64_t>(p, 40) != xxh64(p + kFeaturesHeaderSize, size - kFeaturesHeaderSize))
    return fail("payload_checksum", "payload checksum mismatch");
  const auto j = nlohmann::json::parse(bytes.substr(kFeaturesHeaderSize, js), nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fail("description", "description is not a JSON object");
  if (!j.contains("episodes") || !j["episodes"].is_array() || j["episodes"].size() != num_episodes)
    return fail("description.episodes",
                fmt::format("description does not list the header's {} episode ids", num_episodes));
  FeatureTable t;
  for (const auto& e : j["episodes"]) {
    if (!e.is_string()) return fail("description.episodes", "an episode id is not a string");
    t.episodes.push_back(e.get<std::string>());
  }
  t.description = j.value("description", nlohmann::json::object());
  t.dim = int32_t(dim);
  t.keys.resize(rows);
  for (uint64_t r = 0; r < rows; ++r) {
    t.keys[r].episode = get_le<int32_t>(p, at.episode + 4 * r);
    t.keys[r].start = get_le<int32_t>(p, at.start + 4 * r);
    t.keys[r].goal = get_le<int32_t>(p, at.goal + 4 * r);
  }
  t.values.resize(rows * uint64_t(dim));
  if (!t.values.empty()) std::memcpy(t.values.data(), p + at.values, t.values.size() * 4);
  GALA_RETURN_IF_ERROR(check_table(t, [&](const std::string& field, const std::string& what) {
    return fail(field == "episodes" ? "description.episodes" : field, what);
  }));
  return t;
}

}  // namespace gala::pairs
