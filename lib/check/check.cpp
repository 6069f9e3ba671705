// The checks behind gala-check: a structural walk over every byte of each shard, content
// checks per episode, and dataset-wide checks (duplicates, zero variance, manifest).
#include "check/check.h"

#include <zstd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/file.h"
#include "core/hash.h"
#include "core/parallel.h"
#include "shard/format.h"

namespace gala::check {

namespace fs = std::filesystem;
using shard::BlockHeader;
using shard::BlockKind;
using shard::Codec;
using shard::FormatIssue;

std::string Finding::to_string() const {
  std::string out = severity == Severity::kError ? "error: " : "warning: ";
  out += message;
  if (!where.path.empty()) out += ", " + where.path;
  if (offset) out += fmt::format(", byte {}", *offset);
  ErrorContext rest = where;  // the house order, with the byte offset after the path
  rest.path.clear();
  if (!rest.empty()) out += ", " + rest.to_string();
  out += " [" + check + "]";
  return out;
}

nlohmann::json Finding::to_json() const {
  nlohmann::json j = {{"severity", severity == Severity::kError ? "error" : "warning"},
                      {"check", check},
                      {"message", message},
                      {"shard", where.path}};
  if (offset) j["offset"] = *offset;
  if (!where.episode.empty()) j["episode"] = where.episode;
  if (where.frame) j["frame"] = *where.frame;
  if (where.side) j["side"] = gala::to_string(*where.side);
  if (!where.field.empty()) j["field"] = where.field;
  return j;
}

double SizeBounds::for_kind(const std::string& kind) const {
  if (kind == "human_hand") return human_hand_m;
  if (kind == "dexterous_hand") return dexterous_hand_m;
  return gripper_m;
}

int CheckReport::errors() const {
  int n = 0;
  for (const auto& f : findings) n += f.severity == Severity::kError;
  return n;
}
int CheckReport::warnings() const { return int(findings.size()) - errors(); }

std::string CheckReport::to_text() const {
  std::string out;
  for (const auto& f : findings) out += f.to_string() + "\n";
  const double mb = double(bytes) / 1e6;
  out += fmt::format("checked {} shards, {} episodes, {} frames ({:.1f} MB) in {:.2f} s ({:.0f} MB/s)\n", shards,
                     episodes, frames, mb, seconds, seconds > 0 ? mb / seconds : 0.0);
  if (findings.empty()) {
    out += "no findings\n";
  } else {
    out += fmt::format("{} errors, {} warnings", errors(), warnings());
    if (suppressed) out += fmt::format(" ({} more not listed)", suppressed);
    out += "\n";
  }
  return out;
}

nlohmann::json CheckReport::to_json() const {
  nlohmann::json j;
  j["ok"] = errors() == 0;
  j["summary"] = {{"shards", shards},   {"episodes", episodes}, {"frames", frames},       {"bytes", bytes},
                  {"seconds", seconds}, {"errors", errors()},   {"warnings", warnings()}, {"suppressed", suppressed}};
  auto& fj = j["findings"] = nlohmann::json::array();
  for (const auto& f : findings) fj.push_back(f.to_json());
  return j;
}

namespace {

Finding structural(const std::string& path, uint64_t offset, std::string field, std::string message,
                   std::string check = "structure") {
  Finding f;
  f.check = std::move(check);
  f.where.path = path;
  f.offset = offset;
  f.where.field = std::move(field);
  f.message = std::move(message);
  return f;
}

void add_issues(const std::string& path, const std::vector<FormatIssue>& issues, std::vector<Finding>* out) {
  for (const auto& i : issues) {
    const bool checksum = i.field.find("checksum") != std::string::npos;
    out->push_back(structural(path, i.offset, i.field, i.message, checksum ? "checksum" : "header"));
  }
}

bool all_zero(const unsigned char* p, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (p[i]) return false;
  return true;
}

/// Finds the next offset (64-aligned, after `from`) where a block header checksum holds.
uint64_t resync(const unsigned char* p, uint64_t from, uint64_t limit) {
  for (uint64_t o = from; o + shard::kBlockHeaderSize <= limit; o += shard::kAlignment) {
    if (std::memcmp(p + o, shard::kBlockMagic, 4) != 0) continue;
    uint64_t h;
    std::memcpy(&h, p + o + 56, 8);
    if (h == xxh64(p + o, 56)) return o;
  }
  return limit;
}

// the end of the block area and, when the file has a sound one, its trailer
struct TrailerScan {
  shard::Trailer trailer;
  bool ok = false;
  uint64_t limit = 0;  // end of the block area
};

// the trailer; a truncated file has none
TrailerScan check_trailer(const std::string& path, const unsigned char* p, uint64_t size, std::vector<Finding>* out) {
  TrailerScan t;
  t.limit = size;
  std::vector<FormatIssue> issues;
  if (size % shard::kAlignment != 0) {
    out->push_back(structural(path, size, "file_size",
                              fmt::format("file is {} bytes, not a multiple of 64: the shard is truncated", size),
                              "truncated"));
  } else if (size >= shard::kFileHeaderSize + shard::kTrailerSize) {
    t.ok = shard::decode_trailer(p + size - shard::kTrailerSize, shard::kTrailerSize, size - shard::kTrailerSize,
                                 &t.trailer, &issues);
    if (!t.ok) {
      for (auto& i : issues) {
        Finding f = structural(path, i.offset, i.field, i.message,
                               i.field == "trailer.magic" || i.field == "trailer.file_size" ? "truncated" : "header");
        if (i.field.find("checksum") != std::string::npos) f.check = "checksum";
        out->push_back(std::move(f));
      }
    }
    t.limit = size - shard::kTrailerSize;
  } else {
    out->push_back(
        structural(path, size, "trailer", "file too short for a trailer: the shard is truncated", "truncated"));
  }
  return t;
}

// the payload and padding of the block at `offset` (header `bh`, decoded); false when
// the payload runs past the block area, which ends the walk
bool check_block(const std::string& path, const unsigned char* p, uint64_t offset, uint64_t limit,
                 const BlockHeader& bh, bool verify_payloads, std::vector<Finding>* out) {
  if (bh.stored_size > limit - offset - shard::kBlockHeaderSize) {
    out->push_back(structural(
        path, offset + 8, "block_header.stored_size",
        fmt::format("block claims {} payload bytes, past the end of the block area", bh.stored_size), "truncated"));
    return false;
  }
  const unsigned char* payload = p + offset + shard::kBlockHeaderSize;
  if (verify_payloads && xxh64(payload, bh.stored_size) != bh.payload_xxh64)
    out->push_back(structural(path, offset, "block.payload", "payload checksum mismatch", "checksum"));
  else if (bh.codec == Codec::kZstd) {
    const unsigned long long raw = ZSTD_getFrameContentSize(payload, bh.stored_size);
    if (raw != bh.raw_size)
      out->push_back(structural(path, offset, "block.payload",
                                fmt::format("zstd frame holds {} bytes, header says {}", raw, bh.raw_size), "codec"));
  }
  const uint64_t padded = shard::align_up(bh.stored_size);
  if (!all_zero(payload + bh.stored_size, size_t(padded - bh.stored_size)))
    out->push_back(structural(path, offset + shard::kBlockHeaderSize + bh.stored_size, "block.padding",
                              "padding bytes after a payload are not zero", "padding"));
  return true;
}

// walk every block from the first to the trailer: headers, payloads, padding; the
// blocks found go to `blocks`; returns the offset where the walk stopped
uint64_t walk_blocks(const std::string& path, const unsigned char* p, uint64_t limit, bool verify_payloads,
                     std::map<uint64_t, BlockHeader>* blocks, std::vector<Finding>* out) {
  uint64_t offset = shard::kFileHeaderSize;
  std::vector<FormatIssue> issues;
  while (offset < limit) {
    BlockHeader bh;
    if (offset + shard::kBlockHeaderSize > limit) {
      out->push_back(structural(path, offset, "block_header", "block area ends inside a block header", "truncated"));
      break;
    }
    if (!shard::decode_block_header(p + offset, shard::kBlockHeaderSize, offset, &bh, &issues)) {
      add_issues(path, issues, out);
      issues.clear();
      offset = resync(p, offset + shard::kAlignment, limit);  // keep looking for later damage
      continue;
    }
    if (!check_block(path, p, offset, limit, bh, verify_payloads, out)) break;
    (*blocks)[offset] = bh;
    offset = bh.next_offset(offset);
  }
  return offset;
}

// the index agrees with the blocks
// the array name of each array block of episode header block `header_offset`, by block
// offset (empty when that header is damaged or not JSON)
std::map<uint64_t, std::string> array_names(const unsigned char* p, uint64_t header_offset, const BlockHeader& h) {
  std::map<uint64_t, std::string> out;
  const unsigned char* payload = p + header_offset + shard::kBlockHeaderSize;
  if (xxh64(payload, h.stored_size) != h.payload_xxh64) return out;
  std::string text(reinterpret_cast<const char*>(payload), h.stored_size);
  if (h.codec == Codec::kZstd) {
    if (h.raw_size > (uint64_t(64) << 20)) return out;  // not a header's size
    text.assign(h.raw_size, '\0');
    const size_t n = ZSTD_decompress(text.data(), text.size(), payload, h.stored_size);
    if (ZSTD_isError(n) || n != h.raw_size) return {};
  }
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object() || !j.contains("arrays") || !j["arrays"].is_array()) return out;
  for (const auto& a : j["arrays"])
    if (a.is_object() && a.contains("name") && a["name"].is_string() && a.contains("offset") &&
        a["offset"].is_number_unsigned())
      out[a["offset"].get<uint64_t>()] = a["name"].get<std::string>();
  return out;
}

// names the episode (and, where its header is intact, the array) of each block payload
// finding of this shard, `first` onwards
void name_damaged_blocks(const unsigned char* p, const std::map<uint64_t, BlockHeader>& blocks,
                         const std::vector<shard::IndexEntry>& entries, size_t first, std::vector<Finding>* out) {
  std::map<uint32_t, std::map<uint64_t, std::string>> names;  // by episode ordinal
  for (size_t k = first; k < out->size(); ++k) {
    Finding& f = (*out)[k];
    if (f.where.field != "block.payload" || !f.offset) continue;
    const auto b = blocks.find(*f.offset);
    if (b == blocks.end() || b->second.episode >= entries.size()) continue;
    const shard::IndexEntry& entry = entries[b->second.episode];
    f.where.episode = entry.episode_id;
    if (b->second.kind == BlockKind::kEpisodeHeader) {
      f.where.field = "episode_header";
      continue;
    }
    auto [it, fresh] = names.try_emplace(b->second.episode);
    if (const auto h = blocks.find(entry.header_offset); fresh && h != blocks.end())
      it->second = array_names(p, entry.header_offset, h->second);
    if (const auto name = it->second.find(*f.offset); name != it->second.end()) f.where.field = "arrays/" + name->second;
  }
}

void check_index(const std::string& path, const unsigned char* p, const shard::Trailer& trailer,
                 const std::map<uint64_t, BlockHeader>& blocks, size_t first_finding, std::vector<Finding>* out) {
  auto it = blocks.find(trailer.index_offset);
  if (it == blocks.end() || it->second.kind != BlockKind::kIndex) {
    out->push_back(
        structural(path, trailer.index_offset, "trailer.index_offset", "trailer does not point at an index block"));
    return;
  }
  std::vector<shard::IndexEntry> entries;
  std::vector<FormatIssue> issues;
  const unsigned char* ip = p + trailer.index_offset + shard::kBlockHeaderSize;
  if (!shard::decode_index(ip, size_t(it->second.stored_size), trailer.index_offset, &entries, &issues)) {
    add_issues(path, issues, out);
    return;
  }
  if (entries.size() != trailer.episode_count)
    out->push_back(
        structural(path, trailer.index_offset, "trailer.episode_count",
                   fmt::format("index lists {} episodes, trailer {}", entries.size(), trailer.episode_count)));
  for (size_t i = 0; i < entries.size(); ++i) {
    auto h = blocks.find(entries[i].header_offset);
    if (h == blocks.end() || h->second.kind != BlockKind::kEpisodeHeader || h->second.episode != i) {
      Finding f = structural(path, entries[i].header_offset, "index",
                             fmt::format("index entry {} does not point at its episode header block", i));
      f.where.episode = entries[i].episode_id;
      out->push_back(std::move(f));
    }
  }
  name_damaged_blocks(p, blocks, entries, first_finding, out);
}

}  // namespace

bool check_shard_structure(const MappedFile& file, bool verify_payloads, std::vector<Finding>* out) {
  const std::string& path = file.path();
  const unsigned char* p = file.data();
  const uint64_t size = file.size();
  const size_t before = out->size();
  std::vector<FormatIssue> issues;
  shard::FileHeader fh;
  if (!shard::decode_file_header(p, size, &fh, &issues)) add_issues(path, issues, out);
  if (size < shard::kFileHeaderSize) return false;

  const TrailerScan t = check_trailer(path, p, size, out);
  std::map<uint64_t, BlockHeader> blocks;
  const uint64_t end = walk_blocks(path, p, t.limit, verify_payloads, &blocks, out);
  if (end > t.limit && t.ok)
    out->push_back(structural(path, t.limit, "trailer", "the last block runs into the trailer", "structure"));
  if (t.ok) check_index(path, p, t.trailer, blocks, before, out);
  return out->size() == before;
}

namespace {

struct EpisodeChecker {
  const shard::EpisodeView& e;
  const std::string& path;
  const CheckOptions& o;
  std::vector<Finding>* out;
  uint64_t* suppressed;
  size_t count = 0;

  void add(std::string check, std::string message, std::optional<int64_t> frame = {}, std::optional<Side> side = {},
           std::string field = {}, Severity sev = Severity::kError) {
    if (count++ >= o.max_findings_per_episode) {
      ++*suppressed;
      return;
    }
    Finding f;
    f.severity = sev;
    f.check = std::move(check);
    f.where.path = path;
    f.where.episode = e.id();
    f.where.frame = frame;
    f.where.side = side;
    f.where.field = std::move(field);
    f.message = std::move(message);
    out->push_back(std::move(f));
  }

  void run() {
    const int t = e.num_frames(), n = e.num_points();
    if (o.expected_points > 0 && n != o.expected_points)
      add("points", fmt::format("clouds have {} points, expected {}", n, o.expected_points), {}, {}, "num_points");
    const auto ts = e.timestamps_s();
    int64_t next_bad = shard::first_non_increasing(ts);
    for (int f = 0; f < t; ++f) {
      if (!std::isfinite(ts[size_t(f)]))
        add("nan", "timestamp is not finite", f, {}, "timestamps_s");
      else if (f == next_bad)
        add("timestamps",
            fmt::format("timestamp {:.6f} s does not increase (previous {:.6f} s)", ts[size_t(f)], ts[size_t(f) - 1]),
            f, {}, "timestamps_s");
      if (f == next_bad) next_bad = shard::first_non_increasing(ts, f + 1);
    }
    const auto valid_raw = e.raw("valid");
    const double bound = o.bounds.for_kind(e.embodiment_kind());
    const size_t num_parts = e.info().part_names.size();
    for (int f = 0; f < t; ++f) {
      for (const Side side : kSides) {
        const uint8_t v = valid_raw[shard::Episode::slot(f, side)];
        if (v > 1) add("valid", fmt::format("validity byte is {} (expected 0 or 1)", v), f, side, "valid");
        const auto pts = e.points(f, side);
        const auto ids = e.part_ids(f, side);
        const auto pose = e.pose(f, side);
        if (!v) {
          bool zero = true;
          for (float x : pts) zero &= x == 0.f;
          for (uint8_t id : ids) zero &= id == 0;
          for (double x : pose) zero &= x == 0.0;
          if (!zero) add("zero_fill", "invalid frame is not zero-filled", f, side, "points");
          continue;
        }
        check_cloud(pts, n, bound, f, side);
        if (num_parts > 0) {
          for (uint8_t id : ids) {
            if (id >= num_parts) {
              add("part_ids", fmt::format("part id {} but only {} part names", id, num_parts), f, side, "part_ids");
              break;
            }
          }
        }
        check_pose(pose, f, side);
      }
    }
    check_vector("state", e.info().state_names, [&](int f) { return e.state(f); });
    check_vector("action", e.info().action_names, [&](int f) { return e.action(f); });
    check_camera_poses();
  }

  void check_cloud(std::span<const float> pts, int n, double bound, int f, Side side) {
    // one pass: finiteness, centroid and largest radius (float lanes, vectorisable:
    // a NaN or Inf anywhere makes some r² fail `r² <= FLT_MAX`)
    float cx = 0, cy = 0, cz = 0, r2max = 0;
    int bad = 0;
    const float* p = pts.data();
    for (int i = 0; i < n; ++i) {
      const float x = p[3 * i], y = p[3 * i + 1], z = p[3 * i + 2];
      const float r2 = x * x + y * y + z * z;
      bad |= !(r2 <= std::numeric_limits<float>::max());
      r2max = r2 > r2max ? r2 : r2max;
      cx += x;
      cy += y;
      cz += z;
    }
    const bool finite = bad == 0;
    if (!finite) {
      add("nan", "cloud holds NaN or Inf", f, side, "points");
      return;
    }
    const double rmax = std::sqrt(double(r2max));
    if (rmax > bound)
      add("bounds",
          fmt::format("a point lies {:.3f} m from the wrist (bound {:.2f} m for {})", rmax, bound, e.embodiment_kind()),
          f, side, "points");
    const double c = std::sqrt(double(cx) * cx + double(cy) * cy + double(cz) * cz) / n;
    if (c > o.bounds.centroid_fraction * bound)
      add("centred", fmt::format("cloud centroid is {:.3f} m from the wrist: not in the wrist frame?", c), f, side,
          "points");
  }

  /// A stored pose: finite, rotation block orthonormal with det > 0, last row [0 0 0 1].
  /// `what` names it in messages ("wrist pose", "camera 'wrist' pose").
  void check_pose(std::span<const double> T, int f, std::optional<Side> side, const std::string& what = "wrist pose",
                  const std::string& field = "T_ref_wrist") {
    bool finite = true;
    for (double x : T) finite &= std::isfinite(x);
    if (!finite) {
      add("nan", what + " holds NaN or Inf", f, side, field);
      return;
    }
    double worst = 0;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += T[size_t(4 * k + a)] * T[size_t(4 * k + b)];
        worst = std::max(worst, std::fabs(dot - (a == b ? 1.0 : 0.0)));
      }
    double det =
        T[0] * (T[5] * T[10] - T[6] * T[9]) - T[1] * (T[4] * T[10] - T[6] * T[8]) + T[2] * (T[4] * T[9] - T[5] * T[8]);
    if (worst > o.rotation_tolerance || det < 0)
      add("pose", fmt::format("{} is not a rigid transform (|RᵀR − I| = {:.2g}, det {:.3f})", what, worst, det), f,
          side, field);
    if (T[12] != 0 || T[13] != 0 || T[14] != 0 || T[15] != 1)
      add("pose", what + "'s last row is not [0 0 0 1]", f, side, field);
  }

  /// Optional per-frame camera poses (camera_poses/<camera>; the reader has checked
  /// their dtype and shape).
  void check_camera_poses() {
    for (const shard::CameraInfo& c : e.info().cameras) {
      const std::string& cam = c.name;
      if (!e.has_camera_poses(cam)) continue;
      const std::string what = "camera '" + cam + "' pose", field = "camera_poses/" + cam;
      for (int f = 0; f < e.num_frames(); ++f) check_pose(e.camera_pose(cam, f), f, {}, what, field);
    }
  }

  template <typename Row>
  void check_vector(const char* field, const std::vector<std::string>& names, Row row) {
    const int dims = int(names.size());
    if (dims == 0) return;
    for (int f = 0; f < e.num_frames(); ++f) {
      const auto r = row(f);
      for (int d = 0; d < dims; ++d) {
        if (!std::isfinite(r[size_t(d)])) {
          add("nan", fmt::format("{} value '{}' is not finite", field, names[size_t(d)]), f, {}, field);
          break;
        }
      }
    }
  }
};

struct ShardResult {
  std::vector<Finding> findings;
  int64_t episodes = 0;
  uint64_t frames = 0, bytes = 0, suppressed = 0;
  shard::DatasetStats stats;
  bool stats_ok = true;
  std::vector<shard::IndexEntry> entries;  // when the shard opened
  bool opened = false;
  bool exists = false;
  std::optional<bool> hash_matches;  // whole-file hash against the manifest, when checked
};

ShardResult check_one(const std::string& path, const CheckOptions& o, const shard::ShardRecord* record) {
  ShardResult r;
  auto mapped = MappedFile::open(path, /*populate=*/true);
  if (!mapped.is_ok()) {
    r.findings.push_back(structural(path, 0, "", mapped.status().message(), "io"));
    return r;
  }
  r.exists = true;
  auto file = std::make_shared<const MappedFile>(std::move(mapped).value());
  r.bytes = file->size();
  bool verify_payloads = o.verify_checksums;
  if (record && o.verify_checksums) {
    r.hash_matches = file->size() == record->size_bytes && xxh64(file->data(), file->size()) == record->xxh64;
    verify_payloads = !*r.hash_matches;  // else the file is byte-identical to what the writer recorded
  }
  if (!check_shard_structure(*file, verify_payloads, &r.findings)) return r;
  auto reader = shard::ShardReader::open(file, {.verify_checksums = false});  // verified above
  if (!reader.is_ok()) {
    r.findings.push_back(structural(path, 0, reader.status().where().field, reader.status().message()));
    return r;
  }
  r.opened = true;
  for (int i = 0; i < reader->num_episodes(); ++i) r.entries.push_back(reader->entry(i));
  for (int i = 0; i < reader->num_episodes(); ++i) {
    auto e = reader->episode(i);
    ++r.episodes;
    if (!e.is_ok()) {
      Finding f;
      f.check = "episode";
      f.where.path = path;
      f.where.episode = reader->entry(i).episode_id;
      f.where.field = e.status().where().field;
      f.message = e.status().message();
      r.findings.push_back(std::move(f));
      r.stats_ok = false;
      continue;
    }
    r.frames += uint64_t(e->num_frames());
    if (o.content) {
      EpisodeChecker c{*e, path, o, &r.findings, &r.suppressed};
      c.run();
    }
    const shard::EpisodeHeader& h = e->info();
    auto raw_valid = e->raw("valid");
    auto floats = [&](const char* name) {
      auto b = e->raw(name);
      return std::span<const float>(reinterpret_cast<const float*>(b.data()), b.size() / 4);
    };
    const Status st = r.stats.add_arrays(
        e->embodiment(), h.state_names, h.action_names, e->num_frames(), e->num_points(),
        std::span<const uint8_t>(raw_valid.data(), raw_valid.size()),
        [&](int frame, Side side) { return e->points(frame, side); }, floats("state"), floats("action"));
    if (!st.is_ok()) {
      Finding f;
      f.check = "names";
      f.where.path = path;
      f.where.episode = e->id();
      f.where.field = st.where().field;
      f.message = st.message();
      r.findings.push_back(std::move(f));
      r.stats_ok = false;
    }
  }
  return r;
}

Finding dataset_finding(Severity sev, std::string check, std::string where, std::string message,
                        std::string episode = {}, std::string field = {}) {
  Finding f;
  f.severity = sev;
  f.check = std::move(check);
  f.where.path = std::move(where);
  f.where.episode = std::move(episode);
  f.where.field = std::move(field);
  f.message = std::move(message);
  return f;
}

}  // namespace

/// Every number of the manifest's `counts` agrees with its shard and episode lists
/// (which the other manifest checks compare with the shards).
template <typename Report>
void check_declared_counts(const shard::Manifest& m, const Report& mf) {
  if (m.declared_counts.is_null()) return;
  const nlohmann::json actual = m.to_json()["counts"];
  for (const char* key : {"shards", "episodes", "frames"})
    if (m.declared_counts.value(key, nlohmann::json()) != actual[key])
      mf(fmt::format("counts.{} is {}, the manifest's lists give {}", key,
                     m.declared_counts.value(key, nlohmann::json()).dump(), actual[key].dump()),
         {}, std::string("counts/") + key);
  for (const char* key : {"by_embodiment", "by_dataset"}) {
    const nlohmann::json declared = m.declared_counts.value(key, nlohmann::json::object());
    if (declared == actual[key]) continue;
    for (const auto& [name, value] : actual[key].items())
      if (declared.value(name, nlohmann::json()) != value)
        mf(fmt::format("counts.{}.{} is {}, the manifest's lists give {}", key, name,
                       declared.value(name, nlohmann::json()).dump(), value.dump()),
           {}, std::string("counts/") + key);
    for (const auto& [name, value] : declared.items())
      if (!actual[key].contains(name))
        mf(fmt::format("counts.{} names '{}', which no episode has", key, name), {}, std::string("counts/") + key);
  }
}

namespace {

// every shard on its own, in parallel; the results in the order of `paths`
std::vector<ShardResult> check_each_shard(const std::vector<std::string>& paths, const shard::Manifest* manifest,
                                          const CheckOptions& o) {
  std::vector<ShardResult> results(paths.size());
  Progress progress("check", int64_t(paths.size()), "shards", o.progress);
  parallel_for(
      int64_t(paths.size()),
      [&](int64_t b, int64_t e) {
        for (int64_t i = b; i < e; ++i) {
          const shard::ShardRecord* rec =
              manifest && size_t(i) < manifest->shards.size() ? &manifest->shards[size_t(i)] : nullptr;
          results[size_t(i)] = check_one(paths[size_t(i)], o, rec);
          progress.add();
        }
      },
      o.threads);
  return results;
}

// what the shards add up to across the dataset
struct DatasetTotals {
  shard::DatasetStats stats;
  bool stats_ok = true;
  std::map<std::string, std::string> id_to_shard;
  std::map<uint64_t, std::string> fingerprint_to_id;
};

// episode ids used twice, and episodes with the same content under another id
void check_duplicates(const std::vector<shard::IndexEntry>& entries, const std::string& path, DatasetTotals* totals,
                      CheckReport* report) {
  for (const auto& e : entries) {
    auto [it, fresh] = totals->id_to_shard.emplace(e.episode_id, path);
    if (!fresh)
      report->findings.push_back(
          dataset_finding(Severity::kError, "duplicate", path, "episode id also used in " + it->second, e.episode_id));
    auto [ft, ffresh] = totals->fingerprint_to_id.emplace(e.fingerprint, e.episode_id);
    if (!ffresh && ft->second != e.episode_id)
      report->findings.push_back(dataset_finding(
          Severity::kError, "duplicate", path,
          "same content as episode " + ft->second + " (fingerprint " + hex64(e.fingerprint) + ")", e.episode_id));
  }
}

// the counts and findings of shard `path` (result `r`, its findings moved out) into the
// report, its statistics and episodes into the totals
void merge_shard(ShardResult& r, const std::string& path, DatasetTotals* totals, CheckReport* report) {
  report->episodes += r.episodes;
  report->frames += r.frames;
  report->bytes += r.bytes;
  report->suppressed += r.suppressed;
  for (auto& f : r.findings) report->findings.push_back(std::move(f));
  totals->stats_ok &= r.stats_ok && r.opened;
  if (r.opened && !totals->stats.merge(r.stats).is_ok()) {
    report->findings.push_back(dataset_finding(Severity::kError, "names", path,
                                               "state or action names differ between episodes of one embodiment"));
    totals->stats_ok = false;
  }
  check_duplicates(r.entries, path, totals, report);
}

// zero-variance dimensions across the dataset
void check_zero_variance(const shard::DatasetStats& stats, CheckReport* report) {
  for (const auto& [embodiment, es] : stats.by_embodiment()) {
    for (const auto* vs : {&es.state, &es.action}) {
      const char* field = vs == &es.state ? "state" : "action";
      for (size_t d = 0; d < vs->dims.size(); ++d) {
        if (vs->dims[d].count > 1 && vs->dims[d].min == vs->dims[d].max)
          report->findings.push_back(
              dataset_finding(Severity::kWarning, "zero_variance", "embodiment " + embodiment,
                              fmt::format("{} dimension '{}' is constant ({}) over {} frames", field, vs->names[d],
                                          vs->dims[d].min, vs->dims[d].count),
                              {}, field));
      }
    }
  }
}

// adds a manifest error to the report
struct ManifestFindings {
  CheckReport* report;
  const std::string& manifest_path;
  void operator()(std::string message, std::string episode = {}, std::string field = {}) const {
    report->findings.push_back(dataset_finding(Severity::kError, "manifest", manifest_path, std::move(message),
                                               std::move(episode), std::move(field)));
  }
};

// each listed shard exists and has the size, hash, episodes and frames the manifest gives
void check_manifest_shards(const shard::Manifest& manifest, const std::vector<ShardResult>& results,
                           const ManifestFindings& mf) {
  for (size_t s = 0; s < manifest.shards.size() && s < results.size(); ++s) {
    const auto& rec = manifest.shards[s];
    if (!results[s].exists) {
      mf("shard " + rec.path + " is listed but missing", {}, "shards");
      continue;
    }
    if (results[s].bytes != rec.size_bytes)
      mf(fmt::format("shard {} is {} bytes, manifest says {}", rec.path, results[s].bytes, rec.size_bytes), {},
         "shards/size_bytes");
    else if (results[s].hash_matches == false)
      mf("shard " + rec.path + " does not match its manifest hash", {}, "shards/xxh64");
    const auto& entries = results[s].entries;
    if (results[s].opened && entries.size() != rec.episodes)
      mf(fmt::format("shard {} holds {} episodes, manifest says {}", rec.path, entries.size(), rec.episodes), {},
         "shards/episodes");
    uint64_t frames = 0;
    for (const auto& e : entries) frames += e.num_frames;
    if (results[s].opened && frames != rec.frames)
      mf(fmt::format("shard {} holds {} frames, manifest says {}", rec.path, frames, rec.frames), {}, "shards/frames");
  }
}

// each listed episode is where the manifest places it, with its frames and fingerprint
void check_manifest_episodes(const shard::Manifest& manifest, const std::vector<ShardResult>& results,
                             const ManifestFindings& mf) {
  for (const auto& ep : manifest.episodes) {
    if (ep.shard >= results.size() || !results[ep.shard].opened) continue;
    const auto& entries = results[ep.shard].entries;
    if (ep.index >= entries.size() || entries[ep.index].episode_id != ep.id) {
      mf("manifest places the episode where the shard does not hold it", ep.id, "episodes");
      continue;
    }
    if (entries[ep.index].num_frames != ep.frames)
      mf(fmt::format("episode has {} frames, manifest says {}", entries[ep.index].num_frames, ep.frames), ep.id,
         "episodes/frames");
    if (entries[ep.index].fingerprint != ep.fingerprint)
      mf("content fingerprint differs from the manifest", ep.id, "episodes/fingerprint");
  }
}

// shards in the folder that the manifest does not list
void check_unlisted_shards(const shard::Manifest& manifest, const std::string& manifest_path, CheckReport* report) {
  const fs::path root = fs::path(manifest_path).parent_path();
  std::set<std::string> listed_paths;
  for (const auto& rec : manifest.shards) listed_paths.insert(rec.path);
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(root.empty() ? fs::path(".") : root, ec)) {
    const auto name = entry.path().filename().string();
    if (entry.path().extension() == ".gshard" && !listed_paths.count(name))
      report->findings.push_back(dataset_finding(Severity::kWarning, "manifest", manifest_path,
                                                 "shard " + name + " is in the folder but not in the manifest", {},
                                                 "shards"));
  }
}

// manifest and shards agree
void check_manifest(const shard::Manifest& manifest, const std::string& manifest_path,
                    const std::vector<ShardResult>& results, const DatasetTotals& totals, CheckReport* report) {
  const ManifestFindings mf{report, manifest_path};
  check_manifest_shards(manifest, results, mf);
  check_manifest_episodes(manifest, results, mf);
  int64_t listed = int64_t(manifest.episodes.size());
  if (listed != report->episodes)
    mf(fmt::format("manifest lists {} episodes, shards hold {}", listed, report->episodes), {}, "episodes");
  check_declared_counts(manifest, mf);
  if (listed == 0 && report->episodes == 0)
    report->findings.push_back(dataset_finding(Severity::kError, "empty", manifest_path,
                                               "the dataset holds no episodes (did every input fail?)", {},
                                               "episodes"));
  if (totals.stats_ok && totals.stats.to_json() != manifest.statistics.to_json())
    mf("statistics differ from those recomputed from the shards", {}, "statistics");
  check_unlisted_shards(manifest, manifest_path, report);
}

}  // namespace

CheckReport check_shards(const std::vector<std::string>& paths, const shard::Manifest* manifest,
                         const std::string& manifest_path, const CheckOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  CheckReport report;
  report.shards = int(paths.size());
  std::vector<ShardResult> results = check_each_shard(paths, manifest, o);
  DatasetTotals totals;
  for (size_t s = 0; s < results.size(); ++s) merge_shard(results[s], paths[s], &totals, &report);
  if (totals.stats_ok) check_zero_variance(totals.stats, &report);
  if (manifest) check_manifest(*manifest, manifest_path, results, totals, &report);
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return report;
}

CheckReport check_path(const std::string& path, const CheckOptions& o) {
  std::error_code ec;
  std::string manifest_path = path;
  if (fs::is_directory(path, ec)) manifest_path = (fs::path(path) / shard::kManifestFileName).string();
  if (fs::path(manifest_path).extension() == ".gshard") return check_shards({manifest_path}, nullptr, "", o);
  auto m = shard::Manifest::load(manifest_path);
  if (!m.is_ok()) {
    CheckReport r;
    r.findings.push_back(dataset_finding(Severity::kError, "manifest", manifest_path, m.status().message(), {},
                                         m.status().where().field));
    return r;
  }
  const fs::path root = fs::path(manifest_path).parent_path();
  std::vector<std::string> paths;
  for (const auto& s : m->shards) paths.push_back((root / s.path).string());
  return check_shards(paths, &*m, manifest_path, o);
}

}  // namespace gala::check
