// HDF5 writing through the C API with object time tracking off (deterministic bytes).
#include "synth/h5_writer.h"

#include <hdf5.h>

#include <fmt/format.h>

#include <mutex>

#include "io/hdf5_util.h"

namespace gala::synth {

namespace {
// creation property list of a dataset or group without timestamps
hid_t untimed(hid_t cls) {
  const hid_t p = H5Pcreate(cls);
  H5Pset_obj_track_times(p, 0);
  return p;
}
}  // namespace

Result<H5Writer> H5Writer::create(const std::string& path) {
  std::lock_guard lock(io::hdf5_mutex());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (f < 0) return io_error("cannot create the HDF5 file", {.path = path});
  return H5Writer(path, f);
}

H5Writer::H5Writer(std::string path, int64_t file) : path_(std::move(path)), file_(file) {}
H5Writer::H5Writer(H5Writer&& other) noexcept : path_(std::move(other.path_)), file_(other.file_) { other.file_ = -1; }
H5Writer::~H5Writer() { (void)close(); }

Status H5Writer::close() {
  if (file_ < 0) return Status::ok();
  std::lock_guard lock(io::hdf5_mutex());
  const herr_t e = H5Fclose(hid_t(file_));
  file_ = -1;
  if (e < 0) return io_error("cannot close the HDF5 file", {.path = path_});
  return Status::ok();
}

// opens or creates every group on the way to `name`'s parent (caller holds the lock)
int64_t H5Writer::group_for(const std::string& name) {
  hid_t g = H5Gopen2(hid_t(file_), "/", H5P_DEFAULT);
  size_t at = 0;
  while (g >= 0) {
    const size_t slash = name.find('/', at);
    if (slash == std::string::npos) break;
    const std::string part = name.substr(at, slash - at);
    hid_t next;
    if (H5Lexists(g, part.c_str(), H5P_DEFAULT) > 0) {
      next = H5Gopen2(g, part.c_str(), H5P_DEFAULT);
    } else {
      const hid_t gcpl = untimed(H5P_GROUP_CREATE);
      next = H5Gcreate2(g, part.c_str(), H5P_DEFAULT, gcpl, H5P_DEFAULT);
      H5Pclose(gcpl);
    }
    H5Gclose(g);
    g = next;
    at = slash + 1;
  }
  return g;
}

Status H5Writer::put(const std::string& name, const std::vector<uint64_t>& dims, int64_t file_type, int64_t mem_type,
                     const void* data, size_t count) {
  size_t n = 1;
  for (uint64_t d : dims) n *= size_t(d);
  if (n != count)
    return invalid_argument(fmt::format("{} values for a dataset of {}", count, n), {.path = path_, .field = name});
  std::lock_guard lock(io::hdf5_mutex());
  const hid_t g = hid_t(group_for(name));
  if (g < 0) return io_error("cannot create the group of the dataset", {.path = path_, .field = name});
  std::vector<hsize_t> hd(dims.begin(), dims.end());
  const hid_t sp = H5Screate_simple(int(hd.size()), hd.data(), nullptr);
  const hid_t dcpl = untimed(H5P_DATASET_CREATE);
  const std::string leaf = name.substr(name.find_last_of('/') == std::string::npos ? 0 : name.find_last_of('/') + 1);
  const hid_t ds = H5Dcreate2(g, leaf.c_str(), hid_t(file_type), sp, H5P_DEFAULT, dcpl, H5P_DEFAULT);
  const herr_t w = ds < 0 ? -1 : H5Dwrite(ds, hid_t(mem_type), H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  if (ds >= 0) H5Dclose(ds);
  H5Pclose(dcpl);
  H5Sclose(sp);
  H5Gclose(g);
  if (w < 0) return io_error("cannot write the dataset", {.path = path_, .field = name});
  return Status::ok();
}

Status H5Writer::f64(const std::string& name, const std::vector<uint64_t>& dims, const std::vector<double>& v) {
  return put(name, dims, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v.data(), v.size());
}
Status H5Writer::f32(const std::string& name, const std::vector<uint64_t>& dims, const std::vector<float>& v) {
  return put(name, dims, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, v.data(), v.size());
}
Status H5Writer::i64(const std::string& name, const std::vector<uint64_t>& dims, const std::vector<int64_t>& v) {
  return put(name, dims, H5T_STD_I64LE, H5T_NATIVE_INT64, v.data(), v.size());
}

Status H5Writer::attribute(const std::string& name, const std::string& value) {
  std::lock_guard lock(io::hdf5_mutex());
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(hid_t(file_), name.c_str(), t, sp, H5P_DEFAULT, H5P_DEFAULT);
  const char* c = value.c_str();
  const herr_t w = a < 0 ? -1 : H5Awrite(a, t, &c);
  if (a >= 0) H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
  if (w < 0) return io_error("cannot write the attribute", {.path = path_, .field = name});
  return Status::ok();
}

}  // namespace gala::synth
