// gala._gala.Mano: a MANO model file (docs/formats/mano-model.md), its mesh and
// keypoints for given parameters, and the hand cloud gala-convert writes.
#include <nanobind/stl/string.h>

#include <fmt/format.h>

#include "common.h"
#include "human/hand_cloud.h"
#include "human/mano_io.h"
#include "human/mano_lbs.h"
#include "human/mano_pose.h"
#include "human/mano_synthetic.h"

namespace gala::py {
namespace {

using namespace gala::human;
using Vec = nb::ndarray<const double, nb::ndim<1>, nb::c_contig>;

struct Mano {
  std::shared_ptr<const ManoModel> model;

  ManoParams params(Vec pose, Vec betas, Vec trans, const std::string& hand_mean) const {
    if (hand_mean != "flat" && hand_mean != "add_mean")
      throw StatusError(invalid_argument("hand_mean is '" + hand_mean + "', expected 'flat' or 'add_mean'"));
    ManoParams p;
    p.pose = value(ManoPose::from_axis_angle({pose.data(), pose.shape(0)}, *model,
                                             hand_mean == "flat" ? HandMean::kFlat : HandMean::kAddMean));
    if (betas.shape(0) > size_t(kNumBetas))
      throw StatusError(invalid_argument(fmt::format("{} betas given, MANO has {}", betas.shape(0), kNumBetas)));
    for (size_t k = 0; k < betas.shape(0); ++k) p.betas[Eigen::Index(k)] = betas.data()[k];
    if (trans.shape(0) != 3)
      throw StatusError(invalid_argument(fmt::format("trans has {} values, expected 3", trans.shape(0))));
    p.trans = Eigen::Vector3d(trans.data()[0], trans.data()[1], trans.data()[2]);
    return p;
  }

  // vertices (V, 3) and keypoints (21, 3), metres, camera frame
  nb::tuple forward(Vec pose, Vec betas, Vec trans, const std::string& hand_mean) const {
    const ManoParams p = params(pose, betas, trans, hand_mean);
    ManoWorkspace ws(*model);
    {
      nb::gil_scoped_release release;
      mano_forward(*model, p, LbsOptions{}, &ws);
    }
    const size_t V = size_t(model->num_vertices());
    std::vector<double> vertices(ws.vertices.data(), ws.vertices.data() + V * 3);
    std::vector<double> keypoints(ws.keypoints.data(), ws.keypoints.data() + kNumKeypoints * 3);
    return nb::make_tuple(owned_array(std::move(vertices), {V, 3}),
                          owned_array(std::move(keypoints), {size_t(kNumKeypoints), 3}));
  }

  // the hand cloud of one frame: points (N, 3) float32 in the wrist frame, part ids,
  // T_camera_wrist (4, 4), keypoints (21, 3) camera frame, native action, valid
  nb::dict cloud(Vec pose, Vec betas, Vec trans, const std::string& hand_mean, uint64_t seed,
                 const std::string& episode, int num_points) const {
    const ManoParams p = params(pose, betas, trans, hand_mean);
    HandCloudOptions options;
    options.num_points = num_points;
    HandFrame frame;
    {
      nb::gil_scoped_release release;
      const HandCloudSampler sampler = value(HandCloudSampler::create(*model, seed, episode, options));
      ManoWorkspace ws(*model);
      frame = sampler.make_frame();
      sampler.compute(p, &ws, &frame, 0);
    }
    const size_t n = size_t(frame.points.rows());
    nb::dict d;
    d["valid"] = frame.valid;
    d["points"] = owned_array(std::vector<float>(frame.points.data(), frame.points.data() + n * 3), {n, 3});
    d["parts"] = owned_array(std::move(frame.part_ids), {n});
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> T = frame.T_camera_wrist.matrix();
    d["T_camera_wrist"] = owned_array(std::vector<double>(T.data(), T.data() + 16), {4, 4});
    d["keypoints_camera"] = owned_array(
        std::vector<double>(frame.keypoints_camera.data(), frame.keypoints_camera.data() + kNumKeypoints * 3),
        {size_t(kNumKeypoints), 3});
    const size_t action_size = frame.action.size();
    d["action"] = owned_array(std::move(frame.action), {action_size});
    return d;
  }
};

}  // namespace

void bind_mano(nb::module_& m) {
  nb::class_<Mano>(m, "Mano")
      .def(
          "__init__",
          [](Mano* self, const std::string& path) {
            new (self) Mano{std::make_shared<const ManoModel>(value(load_mano_model(path)))};
          },
          nb::arg("model_path"))
      // gala's procedural hand (not MANO: demos and tests), with the fingertip ids that
      // gala-convert --synthetic-mano uses (smplx)
      .def_static("synthetic",
                  [](const std::string& side_name) {
                    const Side side = parse_side(side_name);
                    ManoModelOptions o;
                    o.tip_vertices = kSmplxTipVertices;
                    return Mano{std::make_shared<const ManoModel>(
                        value(ManoModel::create(make_synthetic_mano_arrays(side), side, o)))};
                  },
                  nb::arg("side"))
      .def_prop_ro("side", [](const Mano& m) { return std::string(to_string(m.model->side())); })
      .def_prop_ro("num_vertices", [](const Mano& m) { return m.model->num_vertices(); })
      .def_prop_ro("faces",
                   [](const Mano& m) {
                     const auto& f = m.model->arrays().faces;
                     std::vector<int32_t> out;
                     for (Eigen::Index r = 0; r < f.rows(); ++r)
                       for (int c = 0; c < 3; ++c) out.push_back(int32_t(f(r, c)));
                     return owned_array(std::move(out), {size_t(f.rows()), 3});
                   },
                   nb::rv_policy::move)
      .def("forward", &Mano::forward, nb::arg("pose"), nb::arg("betas"), nb::arg("trans"),
           nb::arg("hand_mean") = "flat")
      .def("cloud", &Mano::cloud, nb::arg("pose"), nb::arg("betas"), nb::arg("trans"), nb::arg("hand_mean") = "flat",
           nb::arg("seed") = 1, nb::arg("episode") = "", nb::arg("num_points") = 1024);
}

}  // namespace gala::py
