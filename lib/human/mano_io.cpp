// HDF5 (C++ API) reader and writer of the gala MANO model file.
#include "core/file.h"
#include "human/mano_io.h"

#include <H5Cpp.h>
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>
#include <vector>

#include "human/hdf5_limits.h"
#include "core/log.h"

namespace gala::human {
namespace {

struct Reader {
  H5::H5File& file;
  std::string path;

  Status missing(const std::string& name) const {
    return invalid_argument(fmt::format("not a MANO model: dataset '{}' is missing", name),
                            {.path = path, .field = name});
  }

  // reads dataset `name` converted to double, checking its dimensions (-1 = any)
  Result<std::vector<double>> read(const std::string& name, std::vector<hsize_t> expected,
                                   std::vector<hsize_t>* got_dims = nullptr) const {
    if (H5Lexists(file.getId(), name.c_str(), H5P_DEFAULT) <= 0) return missing(name);
    H5::DataSet ds = file.openDataSet(name);
    const H5T_class_t cls = ds.getTypeClass();
    if (cls != H5T_FLOAT && cls != H5T_INTEGER)
      return invalid_argument(fmt::format("dataset '{}' is not numeric", name), {.path = path, .field = name});
    H5::DataSpace sp = ds.getSpace();
    const int rank = sp.getSimpleExtentNdims();
    if (rank < 0 || rank > H5S_MAX_RANK)
      return invalid_argument(fmt::format("dataset '{}' has a damaged dataspace", name), {.path = path, .field = name});
    std::vector<hsize_t> d(static_cast<size_t>(rank));
    if (rank > 0) sp.getSimpleExtentDims(d.data());
    GALA_RETURN_IF_ERROR(check_readable_extent(ds.getId(), d, name, path));
    bool ok = d.size() == expected.size();
    for (size_t i = 0; ok && i < d.size(); ++i) ok = expected[i] == hsize_t(-1) || expected[i] == d[i];
    if (!ok) {
      auto fmt_dims = [](const std::vector<hsize_t>& v, bool any) {
        std::string s;
        for (size_t i = 0; i < v.size(); ++i) {
          if (i) s += "×";
          s += (any && v[i] == hsize_t(-1)) ? std::string("N") : std::to_string(v[i]);
        }
        return s.empty() ? std::string("scalar") : s;
      };
      return invalid_argument(
          fmt::format("dataset '{}' has shape {}, expected {}", name, fmt_dims(d, false), fmt_dims(expected, true)),
          {.path = path, .field = name});
    }
    hsize_t n = 1;
    for (hsize_t x : d) n *= x;
    std::vector<double> out(n);
    if (n) ds.read(out.data(), H5::PredType::NATIVE_DOUBLE);
    if (got_dims) *got_dims = d;
    return out;
  }

  std::string string_attr(const std::string& name) const {
    if (!file.attrExists(name)) return {};
    return string_attribute(file.openAttribute(name), name).value_or(std::string());
  }
};

Result<ManoArrays> read_impl(const std::string& path, ManoFileInfo* info) {
  if (!std::filesystem::exists(path)) return io_error("model file does not exist", {.path = path});
  if (H5Fis_hdf5(path.c_str()) <= 0) return invalid_argument("not a MANO model file: not an HDF5 file", {.path = path});
  H5::H5File file(path, H5F_ACC_RDONLY);
  Reader r{file, path};
  const std::string format = r.string_attr("format");
  if (format.empty())
    return invalid_argument("not a gala MANO model file: missing string attribute 'format'",
                            {.path = path, .field = "format"});
  if (format != kManoFileFormat)
    return invalid_argument(
        fmt::format("not a gala MANO model file: format is '{}', expected '{}'", format, kManoFileFormat),
        {.path = path, .field = "format"});
  ManoFileInfo fi;
  if (!file.attrExists("format_version"))
    return invalid_argument("missing attribute 'format_version'", {.path = path, .field = "format_version"});
  {
    H5::Attribute at = file.openAttribute("format_version");
    if (at.getTypeClass() != H5T_INTEGER)
      return invalid_argument("attribute 'format_version' is not an integer",
                              {.path = path, .field = "format_version"});
    int v = 0;
    at.read(H5::PredType::NATIVE_INT, &v);
    if (v < kManoFileVersionMin || v > kManoFileVersionMax)
      return unsupported(fmt::format("format_version {} is not supported (this build reads {}–{})", v,
                                     kManoFileVersionMin, kManoFileVersionMax),
                         {.path = path, .field = "format_version"});
    fi.version = v;
  }
  const std::string side = r.string_attr("side");
  if (side != "left" && side != "right")
    return invalid_argument(fmt::format("attribute 'side' is '{}', expected 'left' or 'right'", side),
                            {.path = path, .field = "side"});
  fi.side = side == "left" ? Side::kLeft : Side::kRight;
  fi.source = r.string_attr("source");
  fi.left_shapedirs_fix = r.string_attr("left_shapedirs_fix");
  const std::string units = r.string_attr("units");
  if (!units.empty() && units != "m" && units != "mm")
    return invalid_argument(fmt::format("attribute 'units' is '{}', expected 'm' or 'mm'", units),
                            {.path = path, .field = "units"});

  const hsize_t any = hsize_t(-1);
  std::vector<hsize_t> d;
  GALA_ASSIGN_OR_RETURN(std::vector<double> vt, r.read("v_template", {any, 3}, &d));
  const hsize_t V = d[0];
  GALA_ASSIGN_OR_RETURN(std::vector<double> f, r.read("f", {any, 3}, &d));
  const hsize_t F = d[0];
  GALA_ASSIGN_OR_RETURN(std::vector<double> w, r.read("weights", {V, kNumJoints}));
  GALA_ASSIGN_OR_RETURN(std::vector<double> pd, r.read("posedirs", {V, 3, kNumPoseFeatures}));
  GALA_ASSIGN_OR_RETURN(std::vector<double> sd, r.read("shapedirs", {V, 3, kNumBetas}));
  GALA_ASSIGN_OR_RETURN(std::vector<double> jr, r.read("J_regressor", {kNumJoints, V}));
  GALA_ASSIGN_OR_RETURN(std::vector<double> par, r.read("kintree_parents", {kNumJoints}));
  GALA_ASSIGN_OR_RETURN(std::vector<double> hc, r.read("hands_components", {kNumArticulation, kNumArticulation}));
  GALA_ASSIGN_OR_RETURN(std::vector<double> hm, r.read("hands_mean", {kNumArticulation}));

  ManoArrays a;
  const double scale = units == "mm" ? 1e-3 : 1.0;
  a.v_template = Eigen::Map<geometry::Points3d>(vt.data(), Eigen::Index(V), 3) * scale;
  a.faces.resize(Eigen::Index(F), 3);
  for (hsize_t i = 0; i < 3 * F; ++i) a.faces.data()[i] = int32_t(f[i]);
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  a.weights = Eigen::Map<RowMat>(w.data(), Eigen::Index(V), kNumJoints);
  a.posedirs = Eigen::Map<RowMat>(pd.data(), Eigen::Index(3 * V), kNumPoseFeatures) * scale;
  a.shapedirs = Eigen::Map<RowMat>(sd.data(), Eigen::Index(3 * V), kNumBetas) * scale;
  a.j_regressor = Eigen::Map<RowMat>(jr.data(), kNumJoints, Eigen::Index(V));
  for (int j = 0; j < kNumJoints; ++j) a.parents[j] = int(par[j]);
  a.hands_components = Eigen::Map<RowMat>(hc.data(), kNumArticulation, kNumArticulation);
  a.hands_mean = Eigen::Map<Eigen::VectorXd>(hm.data(), kNumArticulation);
  if (info) *info = fi;
  return a;
}

}  // namespace

Result<ManoArrays> read_mano_arrays(const std::string& path, ManoFileInfo* info) {
  H5::Exception::dontPrint();
  try {
    return read_impl(path, info);
  } catch (const H5::Exception& e) {
    clear_hdf5_errors();
    return io_error(fmt::format("HDF5 error reading MANO model: {}", e.getDetailMsg()), {.path = path});
  }
}

Result<ManoModel> load_mano_model(const std::string& path, const ManoModelOptions& options, ManoModelReport* report) {
  ManoFileInfo info;
  GALA_ASSIGN_OR_RETURN(ManoArrays a, read_mano_arrays(path, &info));
  if (info.side == Side::kLeft && info.left_shapedirs_fix != "applied" && info.left_shapedirs_fix != "not-needed")
    log::warn("left MANO model {} was not checked for the left shapedirs defect; load it with load_mano_pair", path);
  Result<ManoModel> m = ManoModel::create(std::move(a), info.side, options, report);
  if (!m.is_ok()) {
    Status s = m.status();
    return s.with_path(path);
  }
  return m;
}

Result<ManoPair> load_mano_pair(const std::string& right_path, const std::string& left_path,
                                const ManoModelOptions& options, ManoModelReport* report) {
  ManoModelReport local;
  ManoModelReport& rep = report ? *report : local;
  ManoFileInfo ri, li;
  GALA_ASSIGN_OR_RETURN(ManoArrays ra, read_mano_arrays(right_path, &ri));
  GALA_ASSIGN_OR_RETURN(ManoArrays la, read_mano_arrays(left_path, &li));
  if (ri.side != Side::kRight)
    return invalid_argument("expected a right-hand model", {.path = right_path, .field = "side"});
  if (li.side != Side::kLeft)
    return invalid_argument("expected a left-hand model", {.path = left_path, .field = "side"});
  Result<bool> fixed = fix_left_shapedirs(&la, ra);
  if (!fixed.is_ok()) {
    Status s = fixed.status();
    return s.with_path(left_path);
  }
  if (*fixed) {
    rep.left_shapedirs_fixed = true;
    rep.notes.push_back(fmt::format("left shapedirs defect found in {}: x rows negated", left_path));
    log::warn("left MANO shapedirs defect found in {}: fixed (x rows negated)", left_path);
  }
  Result<ManoModel> right = ManoModel::create(std::move(ra), Side::kRight, options, &rep);
  if (!right.is_ok()) {
    Status s = right.status();
    return s.with_path(right_path);
  }
  ManoModelOptions lo = options;
  if (options.tip_vertices == kManopthTipVerticesRight) lo.tip_vertices = kManopthTipVerticesLeft;
  Result<ManoModel> left = ManoModel::create(std::move(la), Side::kLeft, lo, &rep);
  if (!left.is_ok()) {
    Status s = left.status();
    return s.with_path(left_path);
  }
  return ManoPair{std::move(left).value(), std::move(right).value()};
}

Status save_mano_arrays(const ManoArrays& a, const ManoFileInfo& info, const std::string& path) {
  H5::Exception::dontPrint();
  const std::string tmp = temporary_path_for(path);
  try {
    H5::H5File file(tmp, H5F_ACC_TRUNC);
    const H5::StrType str(H5::PredType::C_S1, H5T_VARIABLE);
    const H5::DataSpace scalar(H5S_SCALAR);
    auto put_str = [&](const char* name, const std::string& value) {
      file.createAttribute(name, str, scalar).write(str, value);
    };
    put_str("format", kManoFileFormat);
    {
      const int v = info.version;
      file.createAttribute("format_version", H5::PredType::STD_I32LE, scalar).write(H5::PredType::NATIVE_INT, &v);
    }
    put_str("side", std::string(to_string(info.side)));
    put_str("units", "m");
    put_str("source", info.source);
    put_str("left_shapedirs_fix", info.left_shapedirs_fix.empty() ? "unchecked" : info.left_shapedirs_fix);
    auto put = [&](const char* name, const double* data, std::vector<hsize_t> dims) {
      H5::DataSpace sp(int(dims.size()), dims.data());
      file.createDataSet(name, H5::PredType::IEEE_F64LE, sp).write(data, H5::PredType::NATIVE_DOUBLE);
    };
    auto put_int = [&](const char* name, const int32_t* data, std::vector<hsize_t> dims) {
      H5::DataSpace sp(int(dims.size()), dims.data());
      file.createDataSet(name, H5::PredType::STD_I32LE, sp).write(data, H5::PredType::NATIVE_INT32);
    };
    using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const hsize_t V = hsize_t(a.v_template.rows());
    put("v_template", a.v_template.data(), {V, 3});
    put_int("f", a.faces.data(), {hsize_t(a.faces.rows()), 3});
    const RowMat w = a.weights, pd = a.posedirs, sd = a.shapedirs, jr = a.j_regressor, hc = a.hands_components;
    put("weights", w.data(), {V, hsize_t(w.cols())});
    put("posedirs", pd.data(), {V, 3, hsize_t(pd.cols())});
    put("shapedirs", sd.data(), {V, 3, hsize_t(sd.cols())});
    put("J_regressor", jr.data(), {hsize_t(jr.rows()), hsize_t(jr.cols())});
    put_int("kintree_parents", a.parents.data(), {kNumJoints});
    put("hands_components", hc.data(), {hsize_t(hc.rows()), hsize_t(hc.cols())});
    put("hands_mean", a.hands_mean.data(), {hsize_t(a.hands_mean.size())});
    file.close();
  } catch (const H5::Exception& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    return io_error(fmt::format("HDF5 error writing MANO model: {}", e.getDetailMsg()), {.path = path});
  }
  return publish_temporary(tmp, path);
}

}  // namespace gala::human
