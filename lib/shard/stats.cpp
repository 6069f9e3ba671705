// Exact fixed-point sums and the statistics built on them.
#include "shard/stats.h"

#include "core/hash.h"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <limits>

namespace gala::shard {

bool ExactSum::add(double v) {
  if (v == 0.0) return true;
  const uint64_t bits = std::bit_cast<uint64_t>(v);
  const int biased = int((bits >> 52) & 0x7ff);
  // NaN/Inf, and subnormal doubles (far below 2^-320: never a multiple of it) are refused
  if (biased == 0x7ff || biased == 0) return false;
  uint64_t mant = (bits & ((uint64_t(1) << 52) - 1)) | (uint64_t(1) << 52);  // |v| = mant · 2^(biased − 1075)
  int shift = biased - 1075 - kLowExponent;                                  // bit position of mant's lowest bit
  if (shift < 0) {
    if (-shift > 63 || (mant & ((uint64_t(1) << -shift) - 1)) != 0) return false;
    mant >>= -shift;
    shift = 0;
  }
  if (shift + 53 > 64 * kLimbs - 64) return false;  // keep 64 bits of headroom
  // |v| spans limbs [limb, limb + 1]: add it, or subtract it (two's complement, mod
  // 2^704), carrying or borrowing upward only as far as needed
  const int limb = shift / 64, bit = shift % 64;
  const uint64_t part[2] = {mant << bit, bit > 0 ? mant >> (64 - bit) : 0};
  const bool negative = (bits >> 63) != 0;
  uint64_t carry = 0;
  for (int i = limb; i < kLimbs; ++i) {
    const uint64_t p = i - limb < 2 ? part[i - limb] : 0;
    if (i - limb >= 2 && carry == 0) break;
    const uint64_t l = limbs_[i];
    if (!negative) {
      const __uint128_t sum = __uint128_t(l) + p + carry;
      limbs_[i] = uint64_t(sum);
      carry = uint64_t(sum >> 64);
    } else {
      const __uint128_t sub = __uint128_t(p) + carry;
      limbs_[i] = l - uint64_t(sub);
      carry = (__uint128_t(l) < sub) ? 1 : 0;  // borrow
    }
  }
  return true;
}

void ExactSum::merge(const ExactSum& o) {
  uint64_t carry = 0;
  for (int i = 0; i < kLimbs; ++i) {
    const __uint128_t s = __uint128_t(limbs_[i]) + o.limbs_[i] + carry;
    limbs_[i] = uint64_t(s);
    carry = uint64_t(s >> 64);
  }
}

long double ExactSum::value() const {
  const bool negative = (limbs_[kLimbs - 1] >> 63) != 0;
  std::array<uint64_t, kLimbs> mag = limbs_;
  if (negative) {
    uint64_t carry = 1;
    for (auto& l : mag) {
      const uint64_t n = ~l + carry;
      carry = (carry && n == 0) ? 1 : 0;
      l = n;
    }
  }
  long double out = 0;
  for (int i = kLimbs - 1; i >= 0; --i) out += std::ldexp((long double)mag[i], kLowExponent + 64 * i);
  return negative ? -out : out;
}

std::string ExactSum::to_hex() const {
  std::string out;
  for (int i = kLimbs - 1; i >= 0; --i) out += fmt::format("{:016x}", limbs_[i]);
  return out;
}

bool ExactSum::from_hex(const std::string& hex, ExactSum* out) {
  if (hex.size() != size_t(16 * kLimbs)) return false;
  for (int i = 0; i < kLimbs; ++i)  // most significant limb first
    if (!parse_hex64(std::string_view(hex).substr(size_t(16 * (kLimbs - 1 - i)), 16), &out->limbs_[i])) return false;
  return true;
}

void DimStats::add(float v) {
  const double d = v;
  if (count == 0) {
    min = max = d;
  } else {
    min = std::min(min, d);
    max = std::max(max, d);
  }
  ++count;
  sum.add(d);
  sum_sq.add(d * d);  // exact: a float32 square fits a double
}

void DimStats::merge(const DimStats& o) {
  if (o.count == 0) return;
  if (count == 0) {
    min = o.min;
    max = o.max;
  } else {
    min = std::min(min, o.min);
    max = std::max(max, o.max);
  }
  count += o.count;
  sum.merge(o.sum);
  sum_sq.merge(o.sum_sq);
}

double DimStats::mean() const { return count ? double(sum.value() / (long double)count) : 0.0; }

double DimStats::std() const {
  if (count == 0) return 0.0;
  const long double n = count;
  const long double m = sum.value() / n;
  const long double var = sum_sq.value() / n - m * m;
  return var > 0 ? double(std::sqrt(var)) : 0.0;
}

void CloudExtents::merge(const CloudExtents& o) {
  if (o.valid_clouds == 0) return;
  for (int k = 0; k < 3; ++k) {
    min[k] = valid_clouds ? std::min(min[k], o.min[k]) : o.min[k];
    max[k] = valid_clouds ? std::max(max[k], o.max[k]) : o.max[k];
  }
  max_radius_m = std::max(max_radius_m, o.max_radius_m);
  valid_clouds += o.valid_clouds;
}

namespace {

Status merge_names(const std::string& embodiment, const char* what, VectorStats* into,
                   const std::vector<std::string>& names) {
  if (into->dims.empty() && into->names.empty()) {
    into->names = names;
    into->dims.assign(names.size(), DimStats{});
    return Status::ok();
  }
  if (into->names != names) {
    size_t k = 0;
    while (k < names.size() && k < into->names.size() && names[k] == into->names[k]) ++k;
    const std::string a = k < into->names.size() ? "'" + into->names[k] + "'" : "absent";
    const std::string b = k < names.size() ? "'" + names[k] + "'" : "absent";
    return invalid_argument(
        fmt::format("{} of embodiment {} differ between episodes: entry {} is {} in one and {} in another", what,
                    embodiment, k, a, b),
        {.field = what});
  }
  return Status::ok();
}

void add_rows(VectorStats* s, std::span<const float> values) {
  const size_t d = s->names.size();
  if (d == 0) return;
  for (size_t i = 0; i < values.size(); ++i) {
    const float v = values[i];
    if (!std::isfinite(v)) {
      ++s->non_finite;
      continue;
    }
    s->dims[i % d].add(v);
  }
}

nlohmann::json vector_json(const VectorStats& s) {
  nlohmann::json j;
  j["names"] = s.names;
  j["non_finite"] = s.non_finite;
  auto& dims = j["dims"] = nlohmann::json::array();
  for (const auto& d : s.dims) {
    dims.push_back({{"count", d.count},
                    {"mean", d.mean()},
                    {"std", d.std()},
                    {"min", d.min},
                    {"max", d.max},
                    {"sum_fixed", d.sum.to_hex()},
                    {"sum_sq_fixed", d.sum_sq.to_hex()}});
  }
  return j;
}

Result<VectorStats> vector_from_json(const nlohmann::json& j, const std::string& where) {
  VectorStats s;
  try {
    s.names = j.at("names").get<std::vector<std::string>>();
    s.non_finite = j.at("non_finite").get<uint64_t>();
    for (const auto& d : j.at("dims")) {
      DimStats ds;
      ds.count = d.at("count").get<uint64_t>();
      ds.min = d.at("min").get<double>();
      ds.max = d.at("max").get<double>();
      if (!ExactSum::from_hex(d.at("sum_fixed").get<std::string>(), &ds.sum) ||
          !ExactSum::from_hex(d.at("sum_sq_fixed").get<std::string>(), &ds.sum_sq))
        return invalid_argument("bad fixed-point sum", {.field = where});
      s.dims.push_back(ds);
    }
  } catch (const std::exception& e) {
    return invalid_argument(std::string("bad statistics: ") + e.what(), {.field = where});
  }
  if (s.dims.size() != s.names.size())
    return invalid_argument("statistics dims and names differ in length", {.field = where});
  return s;
}

}  // namespace

Status DatasetStats::add_episode(const Episode& e) {
  return add_arrays(
      e.embodiment, e.state_names, e.action_names, e.num_frames(), e.num_points, e.valid,
      [&](int frame, Side side) { return e.points_at(frame, side); }, e.state, e.action);
}

Status DatasetStats::add_arrays(const std::string& embodiment, const std::vector<std::string>& state_names,
                                const std::vector<std::string>& action_names, int frames, int num_points,
                                std::span<const uint8_t> valid, const CloudAt& cloud_at, std::span<const float> state,
                                std::span<const float> action) {
  EmbodimentStats& s = by_embodiment_[embodiment];
  GALA_RETURN_IF_ERROR(merge_names(embodiment, "state_names", &s.state, state_names));
  GALA_RETURN_IF_ERROR(merge_names(embodiment, "action_names", &s.action, action_names));
  ++s.episodes;
  s.frames += uint64_t(frames);
  add_rows(&s.state, state);
  add_rows(&s.action, action);
  for (size_t c = 0; c < size_t(frames) * kNumSides; ++c) {
    if (!valid[c]) continue;
    CloudExtents x;
    x.valid_clouds = 1;
    const float* p = cloud_at(int(c / kNumSides), side_at(int(c % kNumSides))).data();
    // per-axis extents over 4-point chunks: lane k of the 12 accumulators sees axis k % 3
    float lo[12], hi[12];
    for (int k = 0; k < 12; ++k) lo[k] = hi[k] = p[k % 3];
    const int chunks = num_points / 4;
    for (int i = 0; i < chunks; ++i)
      for (int k = 0; k < 12; ++k) {
        const float v = p[12 * i + k];
        lo[k] = v < lo[k] ? v : lo[k];
        hi[k] = v > hi[k] ? v : hi[k];
      }
    for (int i = 4 * chunks; i < num_points; ++i)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], p[3 * i + k]);
        hi[k] = std::max(hi[k], p[3 * i + k]);
      }
    for (int k = 0; k < 3; ++k) {
      x.min[k] = std::min({lo[k], lo[k + 3], lo[k + 6], lo[k + 9]});
      x.max[k] = std::max({hi[k], hi[k + 3], hi[k + 6], hi[k + 9]});
    }
    // largest r² over 8 independent lanes (a max is exact, so the lanes give the bits
    // one running maximum would)
    float r2[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    const int octets = num_points / 8;
    for (int i = 0; i < octets; ++i)
      for (int k = 0; k < 8; ++k) {
        const float* q = p + 3 * (8 * i + k);
        const float d = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
        r2[k] = d > r2[k] ? d : r2[k];
      }
    for (int i = 8 * octets; i < num_points; ++i) {
      const float d = p[3 * i] * p[3 * i] + p[3 * i + 1] * p[3 * i + 1] + p[3 * i + 2] * p[3 * i + 2];
      r2[0] = d > r2[0] ? d : r2[0];
    }
    float r2max = 0;
    for (float d : r2) r2max = d > r2max ? d : r2max;
    x.max_radius_m = std::sqrt(r2max);
    s.clouds.merge(x);
  }
  return Status::ok();
}

Status DatasetStats::check_names(const std::string& embodiment, const std::vector<std::string>& state_names,
                                 const std::vector<std::string>& action_names) const {
  auto it = by_embodiment_.find(embodiment);
  if (it == by_embodiment_.end()) return Status::ok();
  VectorStats state = it->second.state, action = it->second.action;  // small: names and dims
  GALA_RETURN_IF_ERROR(merge_names(embodiment, "state_names", &state, state_names));
  return merge_names(embodiment, "action_names", &action, action_names);
}

Status DatasetStats::merge(const DatasetStats& other) {
  for (const auto& [name, o] : other.by_embodiment_) {
    EmbodimentStats& s = by_embodiment_[name];
    GALA_RETURN_IF_ERROR(merge_names(name, "state_names", &s.state, o.state.names));
    GALA_RETURN_IF_ERROR(merge_names(name, "action_names", &s.action, o.action.names));
    s.episodes += o.episodes;
    s.frames += o.frames;
    for (size_t i = 0; i < o.state.dims.size(); ++i) s.state.dims[i].merge(o.state.dims[i]);
    for (size_t i = 0; i < o.action.dims.size(); ++i) s.action.dims[i].merge(o.action.dims[i]);
    s.state.non_finite += o.state.non_finite;
    s.action.non_finite += o.action.non_finite;
    s.clouds.merge(o.clouds);
  }
  return Status::ok();
}

nlohmann::json DatasetStats::to_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [name, s] : by_embodiment_) {
    j[name] = {{"episodes", s.episodes},
               {"frames", s.frames},
               {"state", vector_json(s.state)},
               {"action", vector_json(s.action)},
               {"clouds",
                {{"valid_clouds", s.clouds.valid_clouds},
                 {"min", s.clouds.min},
                 {"max", s.clouds.max},
                 {"max_radius_m", s.clouds.max_radius_m}}}};
  }
  return j;
}

Result<DatasetStats> DatasetStats::from_json(const nlohmann::json& j) {
  DatasetStats out;
  if (!j.is_object()) return invalid_argument("statistics must be an object", {.field = "statistics"});
  for (const auto& [name, v] : j.items()) {
    EmbodimentStats s;
    const std::string where = "statistics/" + name;
    try {
      s.episodes = v.at("episodes").get<uint64_t>();
      s.frames = v.at("frames").get<uint64_t>();
      const auto& c = v.at("clouds");
      s.clouds.valid_clouds = c.at("valid_clouds").get<uint64_t>();
      s.clouds.min = c.at("min").get<std::array<float, 3>>();
      s.clouds.max = c.at("max").get<std::array<float, 3>>();
      s.clouds.max_radius_m = c.at("max_radius_m").get<float>();
    } catch (const std::exception& e) {
      return invalid_argument(std::string("bad statistics: ") + e.what(), {.field = where});
    }
    if (!v.contains("state") || !v.contains("action"))
      return invalid_argument("statistics lack state or action", {.field = where});
    GALA_ASSIGN_OR_RETURN(s.state, vector_from_json(v.at("state"), where + "/state"));
    GALA_ASSIGN_OR_RETURN(s.action, vector_from_json(v.at("action"), where + "/action"));
    out.by_embodiment_[name] = std::move(s);
  }
  return out;
}

}  // namespace gala::shard
