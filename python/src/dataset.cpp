// gala._gala.Dataset and Episode: a dataset's episodes with their arrays as read-only
// numpy views of the mapped shards (no copy for uncompressed shards).
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fmt/format.h>

#include "common.h"
#include "shard/reader.h"

namespace gala::py {
namespace {

using shard::EpisodeView;

struct Episode {
  std::shared_ptr<const EpisodeView> v;

  nb::capsule owner() const { return keep_alive(v); }
  ErrorContext where() const { return {.episode = v->id()}; }
  void check_frame(int64_t frame) const {
    if (frame < 0 || frame >= v->num_frames())
      throw StatusError(invalid_argument(fmt::format("frame {} out of range [0, {})", frame, v->num_frames()),
                                         {.episode = v->id(), .frame = frame}));
  }
  Array points(int frame, const std::string& side_name) const {
    check_frame(frame);
    const Side side = parse_side(side_name);
    const size_t n = size_t(v->num_points());
    if (v->has_float_points()) return view(v->points(frame, side).data(), {n, 3}, owner());
    return Array(v->points_half(frame, side).data(), {n, 3}, owner(), {}, float16_dtype());
  }
  // every frame of a side: (T, N, 3), strided over the stored layout
  Array side_points(const std::string& side_name) const {
    const Side side = parse_side(side_name);
    const size_t T = size_t(v->num_frames()), n = size_t(v->num_points());
    const int64_t frame_stride = int64_t(v->cloud_stride(side) * n * 3);
    const size_t shape[3] = {T, n, 3};
    const int64_t strides[3] = {frame_stride, 3, 1};
    if (v->has_float_points())
      return Array(v->points(0, side).data(), 3, shape, owner(), strides, nb::dtype<float>());
    return Array(v->points_half(0, side).data(), 3, shape, owner(), strides, float16_dtype());
  }
  Array parts(int frame, const std::string& side_name) const {
    check_frame(frame);
    return view(v->part_ids(frame, parse_side(side_name)).data(), {size_t(v->num_points())}, owner());
  }
  Array side_parts(const std::string& side_name) const {
    const Side side = parse_side(side_name);
    const size_t T = size_t(v->num_frames()), n = size_t(v->num_points());
    const size_t shape[2] = {T, n};
    const int64_t strides[2] = {int64_t(v->cloud_stride(side) * n), 1};
    return Array(v->part_ids(0, side).data(), 2, shape, owner(), strides, nb::dtype<uint8_t>());
  }
  Array wrist_pose(int frame, const std::string& side_name) const {
    check_frame(frame);
    return view(v->pose(frame, parse_side(side_name)).data(), {4, 4}, owner());
  }
  Array side_wrist_poses(const std::string& side_name) const {
    const Side side = parse_side(side_name);
    const size_t shape[3] = {size_t(v->num_frames()), 4, 4};
    const int64_t strides[3] = {int64_t(v->cloud_stride(side) * 16), 4, 1};
    return Array(v->pose(0, side).data(), 3, shape, owner(), strides, nb::dtype<double>());
  }
  Array valid() const {
    return Array(v->raw("valid").data(), {size_t(v->num_frames()), size_t(kNumSides)}, owner(), {},
                 nb::dtype<bool>());
  }
  Array timestamps() const { return view(v->timestamps_s().data(), {size_t(v->num_frames())}, owner()); }
  Array vectors(bool state) const {
    const size_t T = size_t(v->num_frames()), d = size_t(state ? v->state_dims() : v->action_dims());
    const auto raw = v->raw(state ? "state" : "action");
    return Array(raw.data(), {T, d}, owner(), {}, nb::dtype<float>());
  }
  nb::object image_bytes(const std::string& camera, int frame) const {
    check_frame(frame);
    const std::string_view jpeg = value(v->image(camera, frame));
    if (jpeg.empty()) return nb::none();
    return nb::bytes(jpeg.data(), jpeg.size());
  }
  // decoded to RGB rows (height, width, 3); None where the frame has no image
  nb::object image(const std::string& camera, int frame) const {
    check_frame(frame);
    const std::string_view jpeg = value(v->image(camera, frame));
    if (jpeg.empty()) return nb::none();
    cv::Mat bgr;
    {
      nb::gil_scoped_release release;
      bgr = cv::imdecode(cv::Mat(1, int(jpeg.size()), CV_8UC1, const_cast<char*>(jpeg.data())), cv::IMREAD_COLOR);
    }
    if (bgr.empty())
      throw StatusError(data_loss("camera image does not decode",
                                  {.episode = v->id(), .frame = frame, .field = "images/" + camera}));
    std::vector<uint8_t> rgb(size_t(bgr.rows) * size_t(bgr.cols) * 3);
    cv::Mat out(bgr.rows, bgr.cols, CV_8UC3, rgb.data());
    cv::cvtColor(bgr, out, cv::COLOR_BGR2RGB);
    return nb::cast(owned_array(std::move(rgb), {size_t(bgr.rows), size_t(bgr.cols), 3}));
  }
  nb::object camera_pose(const std::string& camera, int frame) const {
    check_frame(frame);
    const auto pose = v->camera_pose(camera, frame);
    if (pose.empty()) return nb::none();
    return nb::cast(view(pose.data(), {4, 4}, owner()));
  }
  std::vector<std::string> cameras() const {
    std::vector<std::string> names;
    for (const auto& c : v->info().cameras) names.push_back(c.name);
    return names;
  }
};

struct Dataset {
  shard::Dataset ds;
  std::string path;

  Episode episode(int64_t i) const {
    if (i < 0 || i >= ds.num_episodes())
      throw StatusError(
          invalid_argument(fmt::format("episode ordinal {} out of range [0, {})", i, ds.num_episodes()), {.path = path}));
    nb::gil_scoped_release release;
    return Episode{std::make_shared<const EpisodeView>(value(ds.episode(i)))};
  }
  nb::object manifest_json() const {
    if (!ds.manifest()) return nb::none();
    return nb::str(ds.manifest()->to_json().dump().c_str());
  }
  std::vector<std::string> shard_paths() const {
    std::vector<std::string> paths;
    for (int i = 0; i < ds.num_shards(); ++i) paths.push_back(ds.shard(i).path());
    return paths;
  }
};

}  // namespace

const shard::Dataset& dataset_of(nb::handle h) { return nb::cast<const Dataset&>(h).ds; }

void bind_dataset(nb::module_& m) {
  nb::class_<Episode>(m, "Episode")
      .def_prop_ro("id", [](const Episode& e) { return e.v->id(); })
      .def_prop_ro("dataset", [](const Episode& e) { return e.v->dataset(); })
      .def_prop_ro("embodiment", [](const Episode& e) { return e.v->embodiment(); })
      .def_prop_ro("kind", [](const Episode& e) { return e.v->embodiment_kind(); })
      .def_prop_ro("fps", [](const Episode& e) { return e.v->info().fps; })
      .def_prop_ro("language", [](const Episode& e) { return e.v->info().language; })
      .def_prop_ro("source_path", [](const Episode& e) { return e.v->info().source_path; })
      .def_prop_ro("pose_frame", [](const Episode& e) { return e.v->info().pose_frame; })
      .def_prop_ro("version", [](const Episode& e) { return e.v->info().version; })
      .def_prop_ro("num_frames", [](const Episode& e) { return e.v->num_frames(); })
      .def_prop_ro("num_points", [](const Episode& e) { return e.v->num_points(); })
      .def_prop_ro("points_half", [](const Episode& e) { return e.v->points_were_half(); })
      .def_prop_ro("part_names", [](const Episode& e) { return e.v->info().part_names; })
      .def_prop_ro("state_names", [](const Episode& e) { return e.v->info().state_names; })
      .def_prop_ro("action_names", [](const Episode& e) { return e.v->info().action_names; })
      .def_prop_ro("cameras", &Episode::cameras)
      .def_prop_ro("header_json", [](const Episode& e) { return e.v->header().dump(); })
      .def("stores_side", [](const Episode& e, const std::string& side) { return e.v->stores_side(parse_side(side)); })
      .def("timestamps", &Episode::timestamps)
      .def("valid", &Episode::valid)
      .def("points", &Episode::points)
      .def("side_points", &Episode::side_points)
      .def("parts", &Episode::parts)
      .def("side_parts", &Episode::side_parts)
      .def("wrist_pose", &Episode::wrist_pose)
      .def("side_wrist_poses", &Episode::side_wrist_poses)
      .def("state", [](const Episode& e) { return e.vectors(true); })
      .def("action", [](const Episode& e) { return e.vectors(false); })
      .def("image", &Episode::image)
      .def("image_bytes", &Episode::image_bytes)
      .def("camera_pose", &Episode::camera_pose);

  nb::class_<Dataset>(m, "Dataset")
      .def(
          "__init__",
          [](Dataset* self, const std::string& path, bool verify_checksums, bool decode_half_points) {
            shard::ReadOptions options{.verify_checksums = verify_checksums, .decode_half_points = decode_half_points};
            new (self) Dataset{value(shard::Dataset::open(path, options)), path};
          },
          nb::arg("path"), nb::arg("verify_checksums") = true, nb::arg("decode_half_points") = false)
      .def("__len__", [](const Dataset& d) { return d.ds.num_episodes(); })
      .def("episode", &Dataset::episode)
      .def("find", [](const Dataset& d, const std::string& id) { return d.ds.find(id); })
      .def("episode_id",
           [](const Dataset& d, int64_t i) {
             if (i < 0 || i >= d.ds.num_episodes())
               throw StatusError(invalid_argument(
                   fmt::format("episode ordinal {} out of range [0, {})", i, d.ds.num_episodes()), {.path = d.path}));
             const auto [shard, index] = d.ds.location(i);
             return d.ds.shard(shard).entry(index).episode_id;
           })
      .def_prop_ro("path", [](const Dataset& d) { return d.path; })
      .def_prop_ro("root", [](const Dataset& d) { return d.ds.root(); })
      .def_prop_ro("shard_paths", &Dataset::shard_paths)
      .def_prop_ro("manifest_json", &Dataset::manifest_json);
}

}  // namespace gala::py
