// Fuzzes an embodiment as a user drops it in: the first byte picks what the input
// replaces in a copy of a shipped embodiment folder: the spec YAML, the URDF or the MJCF
// model; then the embodiment is loaded (spec, model, couplings, mesh repair, clouds) and
// one cloud is computed at the neutral pose. Seeds: the shipped specs and models.
#include <fstream>

#include "embodiment/embodiment.h"
#include "fuzz_util.h"

namespace gala::fuzz {

namespace fs = std::filesystem;

namespace {
// 'S' spec of robotiq_2f85 (URDF + meshes), 'U' its URDF, 'M' the MJCF of xhand_right
// with the xhand_right_mjcf spec
struct Target {
  char tag;
  const char* folder;
  const char* file;
};
constexpr Target kTargets[] = {{'S', "robotiq_2f85", "embodiment.yaml"},
                               {'U', "robotiq_2f85", "model.urdf"},
                               {'M', "xhand_right", "model.xml"},
                               {'Y', "xhand_right_mjcf", "embodiment.yaml"}};
}  // namespace

void init() {
  for (const char* f : {"robotiq_2f85", "xhand_right", "xhand_right_mjcf"})
    fs::copy(source_dir() / "embodiments" / f, scratch() / f,
             fs::copy_options::recursive | fs::copy_options::overwrite_existing);
}

void write_seeds(const fs::path& dir) {
  for (const auto& t : kTargets)
    write_seed(
        dir, std::string(1, t.tag) + "-" + t.folder + "-" + t.file,
        std::string(1, t.tag) + value_or_throw(read_file((source_dir() / "embodiments" / t.folder / t.file).string())));
}

void run_one(const uint8_t* data, size_t size) {
  if (size == 0) return;
  const Target* target = nullptr;
  for (const auto& t : kTargets)
    if (t.tag == char(data[0])) target = &t;
  if (!target) return;
  const std::string original =
      value_or_throw(read_file((source_dir() / "embodiments" / target->folder / target->file).string()));
  write_scratch(std::string(target->folder) + "/" + target->file, data + 1, size - 1);
  const fs::path spec = scratch() / (target->tag == 'M' ? "xhand_right_mjcf" : target->folder) / "embodiment.yaml";
  embodiment::LoadOptions lo;
  lo.points = 64;    // keeps the per-link sampling cheap
  lo.cache = false;  // every mutated spec would be a new start-up cache entry
  if (auto e = embodiment::Embodiment::load(spec, lo); e.is_ok()) {
    const embodiment::Embodiment& emb = **e;
    std::vector<float> xyz(size_t(emb.num_points()) * 3);
    std::vector<uint8_t> parts(size_t(emb.num_points()));
    auto ws = emb.make_workspace();
    for (const auto side : {Side::kLeft, Side::kRight})
      if (emb.has_side(side)) (void)emb.compute_cloud(emb.neutral(), side, *ws, xyz, parts);
  }
  std::ofstream(scratch() / target->folder / target->file, std::ios::binary | std::ios::trunc) << original;
}

}  // namespace gala::fuzz
