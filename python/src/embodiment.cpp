// gala._gala.Embodiment: an embodiment spec loaded with its model, and its end-effector
// clouds for given joint positions (the clouds gala-convert writes).
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "common.h"
#include "embodiment/embodiment.h"

namespace gala::py {
namespace {

using embodiment::Embodiment;

struct PyEmbodiment {
  std::shared_ptr<const Embodiment> e;
  std::vector<int> independent;  ///< position index of each independent movable joint

  std::vector<std::string> joint_names() const {
    std::vector<std::string> names;
    for (const int p : independent) names.push_back(e->model().position_joint(p).name);
    return names;
  }
  // (J, 2): lower, upper; ±inf where a joint has no limits (radians or metres)
  nb::ndarray<nb::numpy> limits() const {
    std::vector<double> out;
    for (const int p : independent) {
      const auto& j = e->model().position_joint(p);
      out.push_back(j.limited ? j.lower : -std::numeric_limits<double>::infinity());
      out.push_back(j.limited ? j.upper : std::numeric_limits<double>::infinity());
    }
    return owned_array(std::move(out), {independent.size(), 2});
  }
  // the positions of every joint from the independent joints' values (mimic joints and
  // couplings follow in forward())
  std::vector<double> positions(nb::ndarray<const double, nb::ndim<1>, nb::c_contig> joints, bool check_limits) const {
    if (joints.shape(0) != independent.size())
      throw StatusError(invalid_argument(fmt::format("{} joint values given, embodiment '{}' has {} independent joints",
                                                     joints.shape(0), e->name(), independent.size()),
                                         {.path = e->spec().spec_path.string()}));
    std::vector<double> q = e->neutral();
    for (size_t k = 0; k < independent.size(); ++k) q[size_t(independent[k])] = joints.data()[k];
    if (check_limits) check(e->check_limits(q));
    return q;
  }
  nb::tuple cloud(nb::ndarray<const double, nb::ndim<1>, nb::c_contig> joints, const std::string& side_name,
                  bool check_limits) const {
    const Side side = parse_side(side_name);
    if (!e->has_side(side))
      throw StatusError(invalid_argument(fmt::format("embodiment '{}' has no {} side", e->name(), to_string(side)),
                                         {.path = e->spec().spec_path.string(), .side = side}));
    const std::vector<double> q = positions(joints, check_limits);
    const size_t n = size_t(e->num_points());
    std::vector<float> xyz(n * 3);
    std::vector<uint8_t> parts(n);
    {
      nb::gil_scoped_release release;
      auto ws = e->make_workspace();
      check(e->compute_cloud(q, side, *ws, xyz, parts));
    }
    return nb::make_tuple(owned_array(std::move(xyz), {n, 3}), owned_array(std::move(parts), {n}));
  }
};

}  // namespace

void bind_embodiment(nb::module_& m) {
  nb::class_<PyEmbodiment>(m, "Embodiment")
      .def(
          "__init__",
          [](PyEmbodiment* self, const std::string& spec_path, const std::string& model_dir, int points, bool cache) {
            embodiment::LoadOptions options;
            options.points = points;
            options.cache = cache;
            options.model_dir = model_dir;
            std::shared_ptr<const Embodiment> e;
            {
              nb::gil_scoped_release release;
              e = value(Embodiment::load(spec_path, options));
            }
            new (self) PyEmbodiment{e, {}};
            for (int p = 0; p < e->model().num_positions(); ++p)
              if (e->model().position_joint(p).mimic_of < 0) self->independent.push_back(p);
          },
          nb::arg("spec_path"), nb::arg("model_dir") = "", nb::arg("points") = 0, nb::arg("cache") = true)
      .def_prop_ro("name", [](const PyEmbodiment& e) { return e.e->name(); })
      .def_prop_ro("kind", [](const PyEmbodiment& e) { return std::string(embodiment::to_string(e.e->spec().kind)); })
      .def_prop_ro("num_points", [](const PyEmbodiment& e) { return e.e->num_points(); })
      .def_prop_ro("sides",
                   [](const PyEmbodiment& e) {
                     std::vector<std::string> sides;
                     for (const Side s : kSides)
                       if (e.e->has_side(s)) sides.push_back(to_string(s));
                     return sides;
                   })
      .def_prop_ro("joint_names", &PyEmbodiment::joint_names)
      .def_prop_ro("joint_limits", &PyEmbodiment::limits, nb::rv_policy::move)
      .def("part_names",
           [](const PyEmbodiment& e, const std::string& side_name) {
             const Side side = parse_side(side_name);
             return e.e->has_side(side) ? e.e->spec().side(side).links : std::vector<std::string>{};
           })
      .def_prop_ro("required_sources", [](const PyEmbodiment& e) { return e.e->required_sources(); })
      .def_prop_ro("neutral",
                   [](const PyEmbodiment& e) {
                     const std::vector<double> q = e.e->neutral();
                     std::vector<double> out;
                     for (const int p : e.independent) out.push_back(q[size_t(p)]);
                     return owned_array(std::move(out), {e.independent.size()});
                   },
                   nb::rv_policy::move)
      .def("cloud", &PyEmbodiment::cloud, nb::arg("joints"), nb::arg("side"), nb::arg("check_limits") = true);
}

}  // namespace gala::py
