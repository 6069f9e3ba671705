// Latent-code sidecar files (docs/formats/latent-codes.md): per episode and start frame,
// the geometric latent codes of the pair (s, s + horizon). Kept torch-free in gala::pairs
// so that policy-training code reads them without linking the trainer.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"

namespace gala::pairs {

inline constexpr char kLatentCodesMagic[8] = {'G', 'A', 'L', 'A', 'L', 'A', 'T', 'C'};
inline constexpr uint16_t kLatentCodesVersion = 1;
/// Code value of a start frame without a pair (s + horizon past the end, or no hand
/// valid at both ends).
inline constexpr int32_t kNoCode = -1;

struct LatentCodes {
  int codes_per_frame = 0;  ///< N_p (UEMR) or 2·N_p (left codes, then right)
  int codebook_size = 0;    ///< K_G: codes are in [0, K_G) or kNoCode
  int horizon = 0;          ///< frames from start to goal
  std::vector<std::string> episode_ids;
  std::vector<int> episode_frames;
  /// Row of each episode's frame 0 in `codes` (rows are codes_per_frame wide).
  std::vector<int64_t> episode_row;
  std::vector<int32_t> codes;
  nlohmann::json description = nlohmann::json::object();  ///< checkpoint, config, dataset hash

  /// Codes of (episode ordinal, start frame): codes_per_frame values.
  const int32_t* at(size_t episode, int frame) const {
    return codes.data() + (size_t(episode_row[episode]) + size_t(frame)) * size_t(codes_per_frame);
  }
  /// Appends an episode of `frames` rows, all kNoCode; returns its ordinal.
  size_t add_episode(const std::string& id, int frames);
  int32_t* at(size_t episode, int frame) {
    return codes.data() + (size_t(episode_row[episode]) + size_t(frame)) * size_t(codes_per_frame);
  }
};

/// Writes atomically. Errors: io_error.
Status write_latent_codes(const std::string& path, const LatentCodes& codes);
/// Reads and checks magic, version, sizes and both checksums (data_loss naming the field).
Result<LatentCodes> read_latent_codes(const std::string& path);

}  // namespace gala::pairs
