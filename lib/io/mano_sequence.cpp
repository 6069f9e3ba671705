// HDF5 (C++ API) reader and writer of the gala MANO sequence file.
#include "core/file.h"
#include "io/mano_sequence.h"

#include <H5Cpp.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <mutex>

#include "human/hdf5_limits.h"
#include "io/hdf5_util.h"

namespace gala::io {
namespace {

constexpr hsize_t kAny = hsize_t(-1);

std::string dims_text(const std::vector<hsize_t>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) s += "×";
    s += v[i] == kAny ? std::string("T") : std::to_string(v[i]);
  }
  return s.empty() ? std::string("scalar") : s;
}

bool exists(const H5::H5Location& loc, const std::string& name) {
  return H5Lexists(loc.getId(), name.c_str(), H5P_DEFAULT) > 0;
}

struct SeqReader {
  H5::H5File& file;
  std::string path;

  Status bad(const std::string& what, const std::string& field) const {
    return invalid_argument(what, {.path = path, .field = field});
  }

  Result<std::vector<hsize_t>> dims(const std::string& name) const {
    if (!exists(file, name)) return bad(fmt::format("dataset '{}' is missing", name), name);
    H5::DataSet ds = file.openDataSet(name);
    const H5T_class_t cls = ds.getTypeClass();
    if (cls != H5T_FLOAT && cls != H5T_INTEGER) return bad(fmt::format("dataset '{}' is not numeric", name), name);
    H5::DataSpace sp = ds.getSpace();
    const int rank = sp.getSimpleExtentNdims();
    if (rank < 0 || rank > H5S_MAX_RANK) return bad(fmt::format("dataset '{}' has a damaged dataspace", name), name);
    std::vector<hsize_t> d(static_cast<size_t>(rank));
    if (!d.empty()) sp.getSimpleExtentDims(d.data());
    GALA_RETURN_IF_ERROR(human::check_readable_extent(ds.getId(), d, name, path));
    return d;
  }

  // reads `name` converted to T (double or float), its dimensions checked against one of
  // the accepted shapes (kAny = any size)
  template <typename T>
  Result<std::vector<T>> read(const std::string& name, const std::vector<std::vector<hsize_t>>& accepted,
                              std::vector<hsize_t>* got = nullptr) const {
    GALA_ASSIGN_OR_RETURN(std::vector<hsize_t> d, dims(name));
    bool ok = false;
    for (const auto& e : accepted) {
      bool m = e.size() == d.size();
      for (size_t i = 0; m && i < d.size(); ++i) m = e[i] == kAny || e[i] == d[i];
      ok = ok || m;
    }
    if (!ok) {
      std::string want;
      for (size_t i = 0; i < accepted.size(); ++i) want += (i ? " or " : "") + dims_text(accepted[i]);
      return bad(fmt::format("dataset '{}' has shape {}, expected {}", name, dims_text(d), want), name);
    }
    hsize_t n = 1;
    for (hsize_t x : d) n *= x;
    std::vector<T> out(n);
    if (n) {
      if constexpr (std::is_same_v<T, double>)
        file.openDataSet(name).read(out.data(), H5::PredType::NATIVE_DOUBLE);
      else if constexpr (std::is_same_v<T, float>)
        file.openDataSet(name).read(out.data(), H5::PredType::NATIVE_FLOAT);
      else
        file.openDataSet(name).read(out.data(), H5::PredType::NATIVE_UINT8);
    }
    if (got) *got = d;
    return out;
  }

  std::optional<std::string> str_attr(const H5::H5Object& obj, const std::string& name) const {
    if (!obj.attrExists(name)) return std::nullopt;
    return human::string_attribute(obj.openAttribute(name), name);
  }

  Result<double> num_attr(const H5::H5Object& obj, const std::string& name) const {
    if (!obj.attrExists(name)) return bad(fmt::format("attribute '{}' is missing", name), name);
    H5::Attribute at = obj.openAttribute(name);
    if (at.getTypeClass() != H5T_FLOAT && at.getTypeClass() != H5T_INTEGER)
      return bad(fmt::format("attribute '{}' is not a number", name), name);
    double v = 0;
    at.read(H5::PredType::NATIVE_DOUBLE, &v);
    return v;
  }
};

// format and format_version: is this a gala MANO sequence this build reads
Status check_format(const SeqReader& r) {
  const auto format = r.str_attr(r.file, "format");
  if (!format) return r.bad("not a gala MANO sequence: missing string attribute 'format'", "format");
  if (*format != kManoSequenceFormat)
    return r.bad(fmt::format("not a gala MANO sequence: format is '{}', expected '{}'", *format, kManoSequenceFormat),
                 "format");
  GALA_ASSIGN_OR_RETURN(double version, r.num_attr(r.file, "format_version"));
  if (version < kManoSequenceVersionMin || version > kManoSequenceVersionMax)
    return unsupported(fmt::format("format_version {} is not supported (this build reads {}–{})", version,
                                   kManoSequenceVersionMin, kManoSequenceVersionMax),
                       {.path = r.path, .field = "format_version"});
  return Status::ok();
}

// fps and the descriptive string attributes; returns the factor from the file's units to metres
Result<double> read_metadata(const SeqReader& r, ManoSequence& s) {
  GALA_ASSIGN_OR_RETURN(s.fps, r.num_attr(r.file, "fps"));
  if (!(s.fps > 0) || !std::isfinite(s.fps)) return r.bad(fmt::format("fps {} is not positive", s.fps), "fps");
  s.language = r.str_attr(r.file, "language").value_or("");
  s.dataset = r.str_attr(r.file, "dataset").value_or("");
  s.episode_id = r.str_attr(r.file, "episode_id").value_or("");
  s.source = r.str_attr(r.file, "source").value_or("");
  s.video = r.str_attr(r.file, "video").value_or("");
  s.left_conversion = r.str_attr(r.file, "left_conversion").value_or("");
  const std::string units = r.str_attr(r.file, "units").value_or("m");
  if (units != "m" && units != "mm") return r.bad(fmt::format("units is '{}', expected 'm' or 'mm'", units), "units");
  return units == "mm" ? 1e-3 : 1.0;
}

// pose_format (with pca_components), hand_mean and tip_vertices
Status read_conventions(const SeqReader& r, ManoSequence& s) {
  const auto pf = r.str_attr(r.file, "pose_format");
  if (!pf) return r.bad("string attribute 'pose_format' is missing", "pose_format");
  if (*pf == "axis_angle") {
    s.pose_format = ManoPoseFormat::kAxisAngle;
  } else if (*pf == "pca") {
    s.pose_format = ManoPoseFormat::kPca;
    GALA_ASSIGN_OR_RETURN(double k, r.num_attr(r.file, "pca_components"));
    if (k < 1 || k > 45 || k != std::floor(k))
      return r.bad(fmt::format("pca_components {} is not an integer in 1–45", k), "pca_components");
    s.pca_components = int(k);
  } else if (*pf == "rotmat") {
    s.pose_format = ManoPoseFormat::kRotmat;
  } else {
    return r.bad(fmt::format("pose_format is '{}', expected 'axis_angle', 'pca' or 'rotmat'", *pf), "pose_format");
  }
  const std::string hm =
      r.str_attr(r.file, "hand_mean").value_or(s.pose_format == ManoPoseFormat::kRotmat ? "flat" : "");
  if (hm == "flat") {
    s.hand_mean = human::HandMean::kFlat;
  } else if (hm == "add_mean") {
    s.hand_mean = human::HandMean::kAddMean;
  } else {
    return r.bad(fmt::format("hand_mean is '{}', expected 'flat' or 'add_mean' (no default: datasets differ)", hm),
                 "hand_mean");
  }
  if (s.pose_format == ManoPoseFormat::kRotmat && s.hand_mean != human::HandMean::kFlat)
    return r.bad("hand_mean must be 'flat' for rotation matrices", "hand_mean");
  const std::string tips = r.str_attr(r.file, "tip_vertices").value_or("smplx");
  if (tips == "smplx") {
    s.tips = TipConvention::kSmplx;
  } else if (tips == "manopth") {
    s.tips = TipConvention::kManopth;
  } else {
    return r.bad(fmt::format("tip_vertices is '{}', expected 'smplx' or 'manopth'", tips), "tip_vertices");
  }
  return Status::ok();
}

// the frame count, from the hands' validity (both hands must agree)
Result<int> read_frame_count(const SeqReader& r) {
  int T = -1;
  for (const Side hand : kSides) {
    const std::string g = to_string(hand);
    if (!exists(r.file, g)) continue;
    GALA_ASSIGN_OR_RETURN(std::vector<hsize_t> d, r.dims(g + "/valid"));
    if (d.size() != 1)
      return r.bad(fmt::format("dataset '{}/valid' has shape {}, expected T", g, dims_text(d)), g + "/valid");
    if (T >= 0 && int(d[0]) != T)
      return r.bad(fmt::format("hands disagree on the frame count: {} vs {}", T, d[0]), g + "/valid");
    T = int(d[0]);
  }
  if (T < 0) return r.bad("no hand in the sequence: neither group 'left' nor group 'right' exists", "left");
  if (T == 0) return r.bad("the sequence has no frames", "valid");
  return T;
}

// optional timestamps_s, finite and non-decreasing
Status read_timestamps(const SeqReader& r, ManoSequence& s) {
  if (!exists(r.file, "timestamps_s")) return Status::ok();
  GALA_ASSIGN_OR_RETURN(s.timestamps_s, r.read<double>("timestamps_s", {{hsize_t(s.num_frames)}}));
  for (int f = 0; f < s.num_frames; ++f)
    if (!std::isfinite(s.timestamps_s[size_t(f)]) || (f && s.timestamps_s[size_t(f)] < s.timestamps_s[size_t(f - 1)]))
      return invalid_argument("timestamps must be finite and non-decreasing",
                              {.path = r.path, .frame = f, .field = "timestamps_s"});
  return Status::ok();
}

// optional camera group: pinhole intrinsics (pixels) and the image size they refer to
Status read_camera(const SeqReader& r, ManoSequence& s) {
  if (!exists(r.file, "camera")) return Status::ok();
  GALA_ASSIGN_OR_RETURN(std::vector<double> K, r.read<double>("camera/intrinsics", {{3, 3}}));
  for (double v : K)
    if (!std::isfinite(v)) return r.bad("camera intrinsics are not finite", "camera/intrinsics");
  if (!(K[0] > 0) || !(K[4] > 0)) return r.bad("camera intrinsics fx, fy must be positive", "camera/intrinsics");
  s.intrinsics = shard::CameraIntrinsics{K[0], K[4], K[2], K[5]};
  H5::Group cam = r.file.openGroup("camera");
  if (cam.attrExists("width")) {
    GALA_ASSIGN_OR_RETURN(double w, r.num_attr(cam, "width"));
    GALA_ASSIGN_OR_RETURN(double h, r.num_attr(cam, "height"));
    s.image_width = int(w);
    s.image_height = int(h);
  }
  return Status::ok();
}

// every valid frame's pose, betas and trans must be finite
Status check_valid_frames_finite(const SeqReader& r, const ManoSequenceSide& h, Side hand, int T, int P) {
  const std::string g = to_string(hand);
  for (int f = 0; f < T; ++f) {
    if (!h.valid[size_t(f)]) continue;
    auto check = [&](const std::vector<double>& a, int n, const char* name) -> Status {
      for (int i = 0; i < n; ++i)
        if (!std::isfinite(a[size_t(f) * size_t(n) + size_t(i)]))
          return invalid_argument(fmt::format("non-finite value at index {} in a valid frame", i),
                                  {.path = r.path, .frame = f, .side = hand, .field = g + "/" + name});
      return Status::ok();
    };
    GALA_RETURN_IF_ERROR(check(h.pose, P, "pose"));
    GALA_RETURN_IF_ERROR(check(h.betas, 10, "betas"));
    GALA_RETURN_IF_ERROR(check(h.trans, 3, "trans"));
  }
  return Status::ok();
}

// the group of one hand (which exists); lengths scaled by `scale` into metres
Status read_side(const SeqReader& r, ManoSequence& s, Side hand, double scale) {
  const std::string g = to_string(hand);
  const int T = s.num_frames, P = s.pose_size();
  const hsize_t t = hsize_t(T);
  ManoSequenceSide& h = s.sides[size_t(index_of(hand))];
  h.present = true;
  GALA_ASSIGN_OR_RETURN(h.valid, r.read<uint8_t>(g + "/valid", {{t}}));
  if (s.pose_format == ManoPoseFormat::kRotmat) {
    GALA_ASSIGN_OR_RETURN(h.pose, r.read<double>(g + "/pose", {{t, 16, 3, 3}}));
  } else {
    GALA_ASSIGN_OR_RETURN(h.pose, r.read<double>(g + "/pose", {{t, hsize_t(P)}}));
  }
  std::vector<hsize_t> bd;
  GALA_ASSIGN_OR_RETURN(std::vector<double> betas, r.read<double>(g + "/betas", {{t, 10}, {10}, {1, 10}}, &bd));
  if (betas.size() == 10) {
    h.betas.resize(size_t(T) * 10);
    for (int f = 0; f < T; ++f) std::copy(betas.begin(), betas.end(), h.betas.begin() + f * 10);
  } else {
    h.betas = std::move(betas);
  }
  GALA_ASSIGN_OR_RETURN(h.trans, r.read<double>(g + "/trans", {{t, 3}}));
  for (double& v : h.trans) v *= scale;
  if (exists(r.file, g + "/vertices")) {
    std::vector<hsize_t> vd;
    GALA_ASSIGN_OR_RETURN(h.vertices, r.read<float>(g + "/vertices", {{t, kAny, 3}}, &vd));
    h.num_vertices = int(vd[1]);
    for (float& v : h.vertices) v = float(v * scale);
  }
  if (exists(r.file, g + "/keypoints")) {
    GALA_ASSIGN_OR_RETURN(h.keypoints, r.read<float>(g + "/keypoints", {{t, 21, 3}}));
    for (float& v : h.keypoints) v = float(v * scale);
  }
  return check_valid_frames_finite(r, h, hand, T, P);
}

Result<ManoSequence> read_impl(const std::string& path) {
  if (!std::filesystem::exists(path)) return io_error("MANO sequence file does not exist", {.path = path});
  if (H5Fis_hdf5(path.c_str()) <= 0) return invalid_argument("not a MANO sequence: not an HDF5 file", {.path = path});
  H5::H5File file(path, H5F_ACC_RDONLY);
  const SeqReader r{file, path};
  GALA_RETURN_IF_ERROR(check_format(r));
  ManoSequence s;
  GALA_ASSIGN_OR_RETURN(const double scale, read_metadata(r, s));
  GALA_RETURN_IF_ERROR(read_conventions(r, s));
  GALA_ASSIGN_OR_RETURN(s.num_frames, read_frame_count(r));
  GALA_RETURN_IF_ERROR(read_timestamps(r, s));
  GALA_RETURN_IF_ERROR(read_camera(r, s));
  for (const Side hand : kSides)
    if (exists(file, to_string(hand))) GALA_RETURN_IF_ERROR(read_side(r, s, hand, scale));
  return s;
}

// every present hand's arrays have the sizes the frame count and pose format imply
Status check_sequence_sizes(const ManoSequence& s, const std::string& path) {
  const size_t T = size_t(s.num_frames);
  const size_t P = size_t(s.pose_size());
  bool any = false;
  for (const Side hand : kSides) {
    const ManoSequenceSide& h = s.sides[size_t(index_of(hand))];
    if (!h.present) continue;
    any = true;
    auto need = [&](const char* field, size_t have, size_t want) -> Status {
      if (have != want)
        return invalid_argument(fmt::format("has {} values, expected {}", have, want),
                                {.path = path, .side = hand, .field = field});
      return Status::ok();
    };
    GALA_RETURN_IF_ERROR(need("valid", h.valid.size(), T));
    GALA_RETURN_IF_ERROR(need("pose", h.pose.size(), T * P));
    GALA_RETURN_IF_ERROR(need("betas", h.betas.size(), T * 10));
    GALA_RETURN_IF_ERROR(need("trans", h.trans.size(), T * 3));
    if (!h.vertices.empty()) GALA_RETURN_IF_ERROR(need("vertices", h.vertices.size(), T * size_t(h.num_vertices) * 3));
    if (!h.keypoints.empty()) GALA_RETURN_IF_ERROR(need("keypoints", h.keypoints.size(), T * 63));
  }
  if (!any) return invalid_argument("a MANO sequence needs at least one hand", {.path = path});
  if (!s.timestamps_s.empty() && s.timestamps_s.size() != T)
    return invalid_argument("timestamps_s length differs from the frame count",
                            {.path = path, .field = "timestamps_s"});
  return Status::ok();
}

// creation properties without object timestamps (HDF5 records them by default), so
// that the same sequence always gives the same bytes
H5::DSetCreatPropList untimed_dataset() {
  H5::DSetCreatPropList p;
  H5Pset_obj_track_times(p.getId(), 0);
  return p;
}
H5::Group untimed_group(H5::H5File& file, const char* name) {
  const hid_t gcpl = H5Pcreate(H5P_GROUP_CREATE);
  H5Pset_obj_track_times(gcpl, 0);
  const hid_t id = H5Gcreate2(file.getId(), name, H5P_DEFAULT, gcpl, H5P_DEFAULT);
  H5Pclose(gcpl);
  if (id < 0) throw H5::GroupIException("createGroup", std::string("cannot create group ") + name);
  H5::Group g(id);
  if (H5Iget_ref(id) > 1) H5Idec_ref(id);  // the wrapper took its own reference
  return g;
}

// attribute and dataset writers of one file; HDF5 errors are thrown as H5::Exception
struct SeqWriter {
  const H5::StrType str{H5::PredType::C_S1, H5T_VARIABLE};
  const H5::DataSpace scalar{H5S_SCALAR};

  void put_str(H5::H5Object& o, const char* name, const std::string& v) const {
    o.createAttribute(name, str, scalar).write(str, v);
  }
  void put_int(H5::H5Object& o, const char* name, int v) const {
    o.createAttribute(name, H5::PredType::STD_I32LE, scalar).write(H5::PredType::NATIVE_INT, &v);
  }
  static void put_f64(H5::Group& g, const std::string& name, const double* d, std::vector<hsize_t> dims) {
    H5::DataSpace sp(int(dims.size()), dims.data());
    g.createDataSet(name, H5::PredType::IEEE_F64LE, sp, untimed_dataset()).write(d, H5::PredType::NATIVE_DOUBLE);
  }
  static void put_f32(H5::Group& g, const std::string& name, const float* d, std::vector<hsize_t> dims) {
    H5::DataSpace sp(int(dims.size()), dims.data());
    g.createDataSet(name, H5::PredType::IEEE_F32LE, sp, untimed_dataset()).write(d, H5::PredType::NATIVE_FLOAT);
  }

  // the root attributes (lengths are always stored in metres)
  void attributes(H5::H5File& file, const ManoSequence& s) const {
    put_str(file, "format", kManoSequenceFormat);
    put_int(file, "format_version", 1);
    {
      const double fps = s.fps;
      file.createAttribute("fps", H5::PredType::IEEE_F64LE, scalar).write(H5::PredType::NATIVE_DOUBLE, &fps);
    }
    put_str(file, "units", "m");
    put_str(file, "language", s.language);
    if (!s.dataset.empty()) put_str(file, "dataset", s.dataset);
    if (!s.episode_id.empty()) put_str(file, "episode_id", s.episode_id);
    if (!s.source.empty()) put_str(file, "source", s.source);
    if (!s.video.empty()) put_str(file, "video", s.video);
    if (!s.left_conversion.empty()) put_str(file, "left_conversion", s.left_conversion);
    put_str(file, "pose_format", pose_format_name(s.pose_format));
    if (s.pose_format == ManoPoseFormat::kPca) put_int(file, "pca_components", s.pca_components);
    put_str(file, "hand_mean", s.hand_mean == human::HandMean::kFlat ? "flat" : "add_mean");
    put_str(file, "tip_vertices", s.tips == TipConvention::kSmplx ? "smplx" : "manopth");
  }

  // the camera group: intrinsics as a 3×3 matrix (pixels) and the image size
  void camera(H5::H5File& file, const shard::CameraIntrinsics& k, int width, int height) const {
    H5::Group cam = untimed_group(file, "camera");
    const double K[9] = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
    put_f64(cam, "intrinsics", K, {3, 3});
    if (width > 0) {
      put_int(cam, "width", width);
      put_int(cam, "height", height);
    }
  }

  // the group of one present hand
  static void side(H5::H5File& file, const ManoSequence& s, Side hand) {
    const hsize_t T = hsize_t(s.num_frames), P = hsize_t(s.pose_size());
    const ManoSequenceSide& h = s.sides[size_t(index_of(hand))];
    H5::Group g = untimed_group(file, to_string(hand));
    {
      const hsize_t tn = T;
      H5::DataSpace sp(1, &tn);
      g.createDataSet("valid", H5::PredType::STD_U8LE, sp, untimed_dataset())
          .write(h.valid.data(), H5::PredType::NATIVE_UINT8);
    }
    if (s.pose_format == ManoPoseFormat::kRotmat)
      put_f64(g, "pose", h.pose.data(), {T, 16, 3, 3});
    else
      put_f64(g, "pose", h.pose.data(), {T, P});
    put_f64(g, "betas", h.betas.data(), {T, 10});
    put_f64(g, "trans", h.trans.data(), {T, 3});
    if (!h.vertices.empty()) put_f32(g, "vertices", h.vertices.data(), {T, hsize_t(h.num_vertices), 3});
    if (!h.keypoints.empty()) put_f32(g, "keypoints", h.keypoints.data(), {T, 21, 3});
  }
};

}  // namespace

const char* pose_format_name(ManoPoseFormat f) {
  switch (f) {
    case ManoPoseFormat::kAxisAngle:
      return "axis_angle";
    case ManoPoseFormat::kPca:
      return "pca";
    case ManoPoseFormat::kRotmat:
      return "rotmat";
  }
  return "?";
}

int ManoSequence::pose_size() const {
  switch (pose_format) {
    case ManoPoseFormat::kAxisAngle:
      return 48;
    case ManoPoseFormat::kPca:
      return 3 + pca_components;
    case ManoPoseFormat::kRotmat:
      return 144;
  }
  return 0;
}

Result<ManoSequence> read_mano_sequence(const std::string& path) {
  std::lock_guard lock(hdf5_mutex());  // serial HDF5: one call into the library at a time
  H5::Exception::dontPrint();
  try {
    return read_impl(path);
  } catch (const H5::Exception& e) {
    human::clear_hdf5_errors();
    return io_error(fmt::format("HDF5 error reading MANO sequence: {}", e.getDetailMsg()), {.path = path});
  }
}

Status write_mano_sequence(const ManoSequence& s, const std::string& path) {
  GALA_RETURN_IF_ERROR(check_sequence_sizes(s, path));
  std::lock_guard lock(hdf5_mutex());
  H5::Exception::dontPrint();
  const std::string tmp = temporary_path_for(path);
  try {
    H5::H5File file(tmp, H5F_ACC_TRUNC);
    const SeqWriter w;
    w.attributes(file, s);
    if (!s.timestamps_s.empty())
      SeqWriter::put_f64(file, "timestamps_s", s.timestamps_s.data(), {hsize_t(s.num_frames)});
    if (s.intrinsics) w.camera(file, *s.intrinsics, s.image_width, s.image_height);
    for (const Side hand : kSides)
      if (s.sides[size_t(index_of(hand))].present) SeqWriter::side(file, s, hand);
    file.close();
  } catch (const H5::Exception& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return io_error(fmt::format("HDF5 error writing MANO sequence: {}", e.getDetailMsg()), {.path = path});
  }
  return publish_temporary(tmp, path);
}

Result<human::ManoParams> mano_params_at(const ManoSequence& s, Side side, int frame, const human::ManoModel& model) {
  const ManoSequenceSide& h = s.sides[size_t(index_of(side))];
  const ErrorContext where{.frame = frame, .side = side, .field = std::string(to_string(side)) + "/pose"};
  const size_t P = size_t(s.pose_size());
  const std::span<const double> pose(h.pose.data() + size_t(frame) * P, P);
  human::ManoParams p;
  Result<human::ManoPose> pr = [&]() -> Result<human::ManoPose> {
    switch (s.pose_format) {
      case ManoPoseFormat::kAxisAngle:
        return human::ManoPose::from_axis_angle(pose, model, s.hand_mean);
      case ManoPoseFormat::kPca:
        return human::ManoPose::from_pca(Eigen::Vector3d(pose[0], pose[1], pose[2]), pose.subspan(3), model,
                                         s.hand_mean);
      case ManoPoseFormat::kRotmat:
        return human::ManoPose::from_rotation_matrices(pose);
    }
    return internal_error("unknown pose format");
  }();
  if (!pr.is_ok()) {
    Status st = pr.status();
    return st.with(where);
  }
  p.pose = *pr;
  for (int i = 0; i < 10; ++i) p.betas[i] = h.betas[size_t(frame) * 10 + size_t(i)];
  for (int i = 0; i < 3; ++i) p.trans[i] = h.trans[size_t(frame) * 3 + size_t(i)];
  return p;
}

}  // namespace gala::io
