// Fuzzes the human-hand inputs through the first byte: 'S' a MANO sequence file, 'O' a
// MANO model file, 'E' an EgoDex HDF5 file; sequences and EgoDex files are converted into
// episodes with the synthetic MANO models (EgoDex through the per-frame fit). HDF5 inputs
// are fuzzed by mutating small valid files. Seeds: one file of each, written by the
// library's writers (sequence, model) or in EgoDex's native layout.
#include <Eigen/Geometry>

#include "fuzz_util.h"
#include "human/egodex.h"
#include "human/mano_io.h"
#include "human/mano_fit.h"
#include "human/mano_synthetic.h"
#include "io/egodex_file.h"
#include "io/human_convert.h"
#include "io/mano_sequence.h"

namespace gala::fuzz {

namespace {
const io::HumanModels* models = nullptr;

Eigen::Matrix4d world_camera(int f) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3 + 0.02 * f, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(0.5, 1.4, -0.2);
  return T;
}

void push_pose(const Eigen::Matrix4d& T, H5Data* d) {
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) d->values.push_back(T(r, c));
}
}  // namespace

void init() {
  static const io::HumanModels m = value_or_throw(io::HumanModels::synthetic());
  models = &m;
}

void write_seeds(const std::filesystem::path& dir) {
  init();
  constexpr int kT = 3;
  // a MANO sequence of both hands in axis-angle parameters
  io::ManoSequence s;
  s.num_frames = kT;
  s.fps = 15;
  s.language = "pick up the mug";
  s.dataset = "hoi4d";
  s.intrinsics = shard::CameraIntrinsics{600, 610, 320, 240};
  s.image_width = 640;
  s.image_height = 480;
  for (int side = 0; side < 2; ++side) {
    auto& h = s.sides[size_t(side)];
    h.present = true;
    for (int f = 0; f < kT; ++f) {
      h.valid.push_back(!(side == 0 && f == 1));
      for (int k = 0; k < 48; ++k) h.pose.push_back(k < 3 ? 0.1 * f : 0.05 * ((k + f) % 5));
      for (int k = 0; k < 10; ++k) h.betas.push_back(0.1 * k);
      for (double x : {side == 0 ? -0.15 : 0.05, 0.02 * f, 0.5}) h.trans.push_back(x);
    }
  }
  const std::string seq = (scratch() / "seed-seq.h5").string();
  throw_if_error(io::write_mano_sequence(s, seq));
  write_seed(dir, "sequence.h5", "S" + value_or_throw(read_file(seq)));
  // a (small) synthetic model file
  const std::string model = (scratch() / "seed-model.h5").string();
  throw_if_error(
      human::save_mano_arrays(human::make_synthetic_mano_arrays(Side::kRight), {.source = "synthetic"}, model));
  write_seed(dir, "model.h5", "O" + value_or_throw(read_file(model)));
  // an EgoDex file: camera, intrinsics, 21 joints per hand with confidences
  std::map<std::string, H5Data> e;
  H5Data cam{{kT, 4, 4}, {}};
  for (int f = 0; f < kT; ++f) push_pose(world_camera(f), &cam);
  e["transforms/camera"] = cam;
  e["camera/intrinsic"] = {{3, 3}, {736.6, 0, 960, 0, 736.6, 540, 0, 0, 1}};
  for (const auto side : {Side::kLeft, Side::kRight}) {
    human::ManoParams p;
    p.trans = Eigen::Vector3d(side == Side::kLeft ? -0.1 : 0.1, 0.0, 0.45);
    const human::Keypoints21 kp = human::mano_keypoints(models->get(side), p);
    const auto names = human::egodex_keypoint_joints(side);
    for (int k = 0; k < human::kNumKeypoints; ++k) {
      H5Data joint{{kT, 4, 4}, {}}, conf{{kT}, {}};
      for (int f = 0; f < kT; ++f) {
        Eigen::Matrix4d Tcj = Eigen::Matrix4d::Identity();
        Tcj.topRightCorner<3, 1>() = kp.row(k).transpose() + Eigen::Vector3d(0.01 * f, 0, 0);
        push_pose(world_camera(f) * Tcj, &joint);
        conf.values.push_back(0.9);
      }
      e["transforms/" + names[size_t(k)]] = joint;
      e["confidences/" + names[size_t(k)]] = conf;
    }
    for (const auto& n : human::egodex_unused_joints(side)) e["transforms/" + n] = cam;
  }
  const auto egodex = scratch() / "part1" / "task" / "0.hdf5";
  write_h5(egodex, e, {{"llm_description", "pour water"}});
  write_seed(dir, "egodex.hdf5", "E" + value_or_throw(read_file(egodex.string())));
}

void run_one(const uint8_t* data, size_t size) {
  if (size == 0) return;
  const uint8_t* body = data + 1;
  const size_t n = size - 1;
  switch (data[0]) {
    case 'S':
      (void)io::convert_mano_sequence(write_scratch("input-seq.h5", body, n), *models, {});
      break;
    case 'O':
      (void)human::load_mano_model(write_scratch("input-model.h5", body, n));
      break;
    case 'E': {
      std::filesystem::create_directories(scratch() / "part1" / "task");
      io::EgoDexConvertOptions o;
      o.fit.max_iterations = 5;  // the fit's cost is not what is fuzzed
      (void)io::convert_egodex(write_scratch("part1/task/input.hdf5", body, n), *models, o, {});
      break;
    }
    default:
      break;
  }
}

}  // namespace gala::fuzz
