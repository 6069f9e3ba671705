// Writes what the numpy peer (mano_numpy_peer.py) needs to repeat BM_HandFrame's work, as
// .npy files in one folder: the synthetic right model's arrays, the sampler's 1024 faces and
// barycentrics, the 64 benchmark frames' parameters, and the C++ outputs (points in the wrist
// frame, T_camera_wrist, native action) to check the peer against.
// Usage: human_peer_export <folder>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_params.h"
#include "human/hand_cloud.h"
#include "human/mano_synthetic.h"

namespace gala::human {
namespace {

// NPY format 1.0: magic, version, little-endian header length, a Python dict literal padded
// with spaces to a multiple of 64 bytes and ending in '\n', then the C-order data
template <typename T>
void write_npy(const std::filesystem::path& path, const char* dtype, const std::vector<int64_t>& shape, const T* data) {
  std::string dims;
  int64_t count = 1;
  for (int64_t d : shape) {
    dims += std::to_string(d) + ",";
    count *= d;
  }
  std::string header = "{'descr': '" + std::string(dtype) + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::ofstream f(path, std::ios::binary);
  f.write("\x93NUMPY\x01\x00", 8);
  const uint16_t len = uint16_t(header.size());
  f.write(reinterpret_cast<const char*>(&len), 2);
  f.write(header.data(), std::streamsize(header.size()));
  f.write(reinterpret_cast<const char*>(data), std::streamsize(sizeof(T) * size_t(count)));
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

// row-major copies of the model arrays (Eigen's dynamic matrices are column-major)
std::vector<double> row_major(const Eigen::MatrixXd& m) {
  std::vector<double> out;
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) out.push_back(m(r, c));
  return out;
}

void export_model(const ManoModel& m, const std::filesystem::path& dir) {
  const ManoArrays& a = m.arrays();
  const int64_t V = m.num_vertices(), F = m.num_faces();
  write_npy(dir / "v_template.npy", "<f8", {V, 3}, a.v_template.data());  // row-major Points3d
  write_npy(dir / "shapedirs.npy", "<f8", {V, 3, kNumBetas}, row_major(a.shapedirs).data());
  write_npy(dir / "posedirs.npy", "<f8", {V, 3, kNumPoseFeatures}, row_major(a.posedirs).data());
  write_npy(dir / "j_regressor.npy", "<f8", {kNumJoints, V}, row_major(a.j_regressor).data());
  write_npy(dir / "weights.npy", "<f8", {V, kNumJoints}, row_major(a.weights).data());
  std::vector<int32_t> faces;
  for (int64_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) faces.push_back(a.faces(f, k));
  write_npy(dir / "faces.npy", "<i4", {F, 3}, faces.data());
  write_npy(dir / "parents.npy", "<i4", {kNumJoints}, kManoParents.data());
  write_npy(dir / "tip_vertices.npy", "<i4", {5}, m.tip_vertices().data());
}

void run(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  const ManoModel m = value_or_throw(make_synthetic_mano(Side::kRight));
  export_model(m, dir);
  const HandCloudSampler s = value_or_throw(HandCloudSampler::create(m, 1, "bench", HandCloudOptions{}));
  const int64_t N = s.samples().size();
  write_npy(dir / "sample_face.npy", "<i4", {N}, s.samples().face.data());
  write_npy(dir / "sample_barycentric.npy", "<f4", {N, 3}, s.samples().barycentric.data());
  constexpr int kFrames = 64;  // BM_HandFrame's frames
  std::vector<double> rot, betas, trans, T_cw;
  std::vector<float> points, action;
  ManoWorkspace ws(m);
  HandFrame f = s.make_frame();
  for (int i = 0; i < kFrames; ++i) {
    const ManoParams p = bench_params(m, 0.1 * i);
    for (const auto& R : p.pose.rotations)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) rot.push_back(R(r, c));
    betas.insert(betas.end(), p.betas.data(), p.betas.data() + kNumBetas);
    trans.insert(trans.end(), p.trans.data(), p.trans.data() + 3);
    s.compute(p, &ws, &f, i);
    points.insert(points.end(), f.points.data(), f.points.data() + 3 * N);
    action.insert(action.end(), f.action.begin(), f.action.end());
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) T_cw.push_back(f.T_camera_wrist.matrix()(r, c));
  }
  write_npy(dir / "rotations.npy", "<f8", {kFrames, kNumJoints, 3, 3}, rot.data());
  write_npy(dir / "betas.npy", "<f8", {kFrames, kNumBetas}, betas.data());
  write_npy(dir / "trans.npy", "<f8", {kFrames, 3}, trans.data());
  write_npy(dir / "cpp_points.npy", "<f4", {kFrames, N, 3}, points.data());
  write_npy(dir / "cpp_action.npy", "<f4", {kFrames, int64_t(f.action.size())}, action.data());
  write_npy(dir / "cpp_T_camera_wrist.npy", "<f8", {kFrames, 4, 4}, T_cw.data());
}

}  // namespace
}  // namespace gala::human

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <folder>\n", argv[0]);
    return 2;
  }
  gala::human::run(argv[1]);
  return 0;
}
