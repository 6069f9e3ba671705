// Latent-code sidecar writer and reader.
#include "core/bytes.h"
#include "pairs/latent_codes.h"

#include <cstring>

#include "core/file.h"
#include "core/hash.h"

namespace gala::pairs {
namespace {

uint64_t align64(uint64_t n) { return (n + 63) / 64 * 64; }

}  // namespace

size_t LatentCodes::add_episode(const std::string& id, int frames) {
  episode_ids.push_back(id);
  episode_frames.push_back(frames);
  episode_row.push_back(int64_t(codes.size() / size_t(std::max(1, codes_per_frame))));
  codes.resize(codes.size() + size_t(frames) * size_t(codes_per_frame), kNoCode);
  return episode_ids.size() - 1;
}

Status write_latent_codes(const std::string& path, const LatentCodes& c) {
  nlohmann::json eps = nlohmann::json::array();
  for (size_t i = 0; i < c.episode_ids.size(); ++i)
    eps.push_back({{"id", c.episode_ids[i]}, {"frames", c.episode_frames[i]}, {"row", c.episode_row[i]}});
  const nlohmann::json j = {{"format", "gala-latent-codes"},
                            {"version", kLatentCodesVersion},
                            {"episodes", eps},
                            {"description", c.description}};
  const std::string js = j.dump();
  const uint64_t data_at = 64 + align64(js.size());
  std::string out(data_at + c.codes.size() * 4, '\0');
  std::memcpy(out.data() + 64, js.data(), js.size());
  if (!c.codes.empty()) std::memcpy(out.data() + data_at, c.codes.data(), c.codes.size() * 4);
  std::memcpy(out.data(), kLatentCodesMagic, 8);
  put_le<uint16_t>(&out, 8, kLatentCodesVersion);
  put_le<uint32_t>(&out, 12, 64);
  put_le<uint32_t>(&out, 16, uint32_t(c.codes_per_frame));
  put_le<uint32_t>(&out, 20, uint32_t(c.codebook_size));
  put_le<int32_t>(&out, 24, c.horizon);
  put_le<uint32_t>(&out, 28, uint32_t(c.episode_ids.size()));
  put_le<uint64_t>(&out, 32, js.size());
  put_le<uint64_t>(&out, 40, xxh64(out.data() + 64, out.size() - 64));
  put_le<uint64_t>(&out, 48, c.codes.size() / size_t(std::max(1, c.codes_per_frame)));
  put_le<uint64_t>(&out, 56, xxh64(out.data(), 56));
  return write_file_atomic(path, out);
}

Result<LatentCodes> read_latent_codes(const std::string& path) {
  GALA_ASSIGN_OR_RETURN(const std::string bytes, read_file(path));
  const auto fail = [&](const std::string& field, const std::string& what) {
    return data_loss(what, ErrorContext{.path = path, .field = field});
  };
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  if (bytes.size() < 64) return fail("header", "file is shorter than the 64-byte header");
  if (std::memcmp(p, kLatentCodesMagic, 8) != 0) return fail("header.magic", "not a gala latent-code file (bad magic)");
  if (get_le<uint64_t>(p, 56) != xxh64(p, 56)) return fail("header.checksum", "header checksum mismatch");
  const uint16_t version = get_le<uint16_t>(p, 8);
  if (version != kLatentCodesVersion)
    return fail("header.version",
                "unsupported latent-code file version " + std::to_string(version) + " (this build reads 1)");
  LatentCodes c;
  c.codes_per_frame = int(get_le<uint32_t>(p, 16));
  c.codebook_size = int(get_le<uint32_t>(p, 20));
  c.horizon = get_le<int32_t>(p, 24);
  const uint32_t episodes = get_le<uint32_t>(p, 28);
  const uint64_t js = get_le<uint64_t>(p, 32);
  const uint64_t rows = get_le<uint64_t>(p, 48);
  const uint64_t data_at = 64 + align64(js);
  if (c.codes_per_frame <= 0) return fail("header.codes_per_frame", "codes per frame is zero");
  if (js > bytes.size() || data_at + rows * uint64_t(c.codes_per_frame) * 4 != bytes.size())
    return fail("header.rows", "file size " + std::to_string(bytes.size()) + " does not match the header");
  if (get_le<uint64_t>(p, 40) != xxh64(p + 64, bytes.size() - 64))
    return fail("payload_checksum", "payload checksum mismatch");
  const auto j = nlohmann::json::parse(bytes.substr(64, js), nullptr, false);
  if (j.is_discarded() || !j.contains("episodes") || j["episodes"].size() != episodes)
    return fail("description", "description is not valid JSON or lists another episode count");
  int64_t expect_row = 0;
  for (const auto& e : j["episodes"]) {
    c.episode_ids.push_back(e.at("id").get<std::string>());
    c.episode_frames.push_back(e.at("frames").get<int>());
    c.episode_row.push_back(e.at("row").get<int64_t>());
    if (c.episode_row.back() != expect_row) return fail("description.episodes", "episode rows are not contiguous");
    expect_row += c.episode_frames.back();
  }
  if (uint64_t(expect_row) != rows) return fail("header.rows", "episode frames do not add up to the row count");
  c.description = j.value("description", nlohmann::json::object());
  c.codes.resize(rows * uint64_t(c.codes_per_frame));
  if (!c.codes.empty()) std::memcpy(c.codes.data(), p + data_at, c.codes.size() * 4);
  return c;
}

}  // namespace gala::pairs
