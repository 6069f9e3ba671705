// Fuzzes dexterous-hand joint logs through the first byte: 'C' a CSV log, 'H' an HDF5
// log read through a fixed descriptor, 'D' an HDF5 descriptor (JSON), 'M' a GR00T
// modality.json. Logs are converted into episodes with the shipped XHand right hand.
// Seeds: a CSV and an HDF5 log of that hand, the descriptor and a modality.
#include <nlohmann/json.hpp>

#include <fmt/format.h>

#include "embodiment/embodiment.h"
#include "fuzz_util.h"
#include "io/joint_log.h"

namespace gala::fuzz {

namespace {
std::shared_ptr<const embodiment::Embodiment> hand;
io::Hdf5LogDescriptor descriptor;

std::vector<std::string> joint_names() { return hand->required_sources(); }

std::string descriptor_json() {
  return nlohmann::json({{"time", {{"dataset", "t"}, {"unit", "s"}}},
                         {"columns", {{{"dataset", "q"}, {"names", joint_names()}}}},
                         {"language_attribute", "task"}})
      .dump(1);
}

io::JointEpisodeOptions episode_options() {
  io::JointEpisodeOptions o;
  o.embodiments = {hand};
  return o;
}
}  // namespace

void init() {
  embodiment::LoadOptions lo;
  lo.points = 64;
  hand = value_or_throw(embodiment::Embodiment::load(source_dir() / "embodiments" / "xhand_right", lo));
  const std::string d = (scratch() / "log.json").string();
  throw_if_error(write_file_atomic(d, descriptor_json()));
  descriptor = value_or_throw(io::load_hdf5_descriptor(d));
}

void write_seeds(const std::filesystem::path& dir) {
  init();
  const auto names = joint_names();
  std::string csv = "time";
  for (const auto& n : names) csv += "," + n;
  csv += "\n";
  H5Data t{{4}, {}}, q{{4, uint64_t(names.size())}, {}};
  for (int f = 0; f < 4; ++f) {
    csv += fmt::format("{}", 0.1 * f);
    t.values.push_back(0.1 * f);
    for (size_t j = 0; j < names.size(); ++j) {
      csv += fmt::format(",{}", 0.05 * double(f + j % 3));
      q.values.push_back(0.05 * double(f + j % 3));
    }
    csv += "\n";
  }
  write_seed(dir, "log.csv", "C" + csv);
  const auto h5 = scratch() / "seed.h5";
  write_h5(h5, {{"t", t}, {"q", q}}, {{"task", "wave"}});
  write_seed(dir, "log.h5", "H" + value_or_throw(read_file(h5.string())));
  write_seed(dir, "descriptor.json", "D" + descriptor_json());
  write_seed(
      dir, "modality.json",
      R"(M{"state": {"right_hand": {"start": 0, "end": 12}}, "action": {"right_hand": {"start": 0, "end": 12}}})");
}

void run_one(const uint8_t* data, size_t size) {
  if (size == 0) return;
  const uint8_t* body = data + 1;
  const size_t n = size - 1;
  switch (data[0]) {
    case 'C': {
      io::JointLogReadOptions read;
      (void)io::read_joint_log_episode(write_scratch("input.csv", body, n), read, episode_options());
      break;
    }
    case 'H': {
      io::JointLogReadOptions read;
      read.hdf5 = descriptor;
      (void)io::read_joint_log_episode(write_scratch("input.h5", body, n), read, episode_options());
      break;
    }
    case 'D':
      (void)io::load_hdf5_descriptor(write_scratch("input-descriptor.json", body, n));
      break;
    case 'M':
      (void)io::parse_modality(std::string(reinterpret_cast<const char*>(body), n), "modality.json");
      break;
    default:
      break;
  }
}

}  // namespace gala::fuzz
