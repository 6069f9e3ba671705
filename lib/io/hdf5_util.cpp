// Read-only HDF5 access for the raw-format readers, through the HDF5 C++ API under one
// process-wide lock.
#include "io/hdf5_util.h"

#include <H5Cpp.h>
#include <pthread.h>

#include <fmt/format.h>

#include "human/hdf5_limits.h"

namespace gala::io {

std::mutex& hdf5_mutex() {
  static std::mutex m;
  // a process forked while another thread holds the lock (batch isolation forks per
  // input) must not inherit it locked: fork waits for it and both sides release it
  static const bool fork_safe = [] {
    return pthread_atfork([] { m.lock(); }, [] { m.unlock(); }, [] { m.unlock(); }) == 0;
  }();
  (void)fork_safe;
  return m;
}

int64_t H5Array::cols() const {
  int64_t n = 1;
  for (size_t i = 1; i < shape.size(); ++i) n *= shape[i];
  return n;
}

std::string shape_string(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + ")";
}

struct H5Reader::Impl {
  std::string path;
  std::unique_ptr<H5::H5File> file;
  // the last copy closes the file under the lock; an Impl whose open failed holds no
  // file and must not lock (open() fails while it already holds the lock)
  ~Impl() {
    if (!file) return;
    std::lock_guard lock(hdf5_mutex());
    try {
      file.reset();
    } catch (const H5::Exception&) {
    }
  }
};

namespace {

std::string clean(const std::string& name) {
  std::string s = name;
  while (!s.empty() && s.front() == '/') s.erase(s.begin());
  while (!s.empty() && s.back() == '/') s.pop_back();
  return s;
}

/// Object type at `name` (every path component checked in turn), or H5I_BADID.
H5I_type_t object_type(hid_t file, const std::string& name) {
  const std::string n = clean(name);
  if (n.empty()) return H5I_GROUP;
  size_t at = 0;
  while (true) {
    const size_t slash = n.find('/', at);
    const std::string prefix = n.substr(0, slash);
    if (H5Lexists(file, prefix.c_str(), H5P_DEFAULT) <= 0) return H5I_BADID;
    if (slash == std::string::npos) break;
    at = slash + 1;
  }
  const hid_t obj = H5Oopen(file, n.c_str(), H5P_DEFAULT);
  if (obj < 0) return H5I_BADID;
  const H5I_type_t t = H5Iget_type(obj);
  H5Oclose(obj);
  return t;
}

/// The dimensions of a dataspace; a damaged one (negative rank) is an error.
Result<std::vector<hsize_t>> extent(const H5::DataSpace& sp, const std::string& dataset, const std::string& path) {
  const int rank = sp.getSimpleExtentNdims();
  if (rank < 0 || rank > H5S_MAX_RANK)
    return invalid_argument(fmt::format("dataset '{}' has a damaged dataspace (rank {})", dataset, rank),
                            {.path = path, .field = dataset});
  std::vector<hsize_t> dims(static_cast<size_t>(rank));
  if (!dims.empty() && sp.getSimpleExtentDims(dims.data()) < 0)
    return invalid_argument(fmt::format("dataset '{}' has a damaged dataspace", dataset),
                            {.path = path, .field = dataset});
  return dims;
}

std::string h5_message(const H5::Exception& e) {
  human::clear_hdf5_errors();
  std::string m = e.getDetailMsg();
  return m.empty() ? e.getFuncName() : m;
}

std::optional<nlohmann::json> read_attribute(const H5::Attribute& a) {
  const H5T_class_t cls = a.getTypeClass();
  const H5::DataSpace sp = a.getSpace();
  const hssize_t n = sp.getSimpleExtentNpoints();
  if (cls == H5T_STRING) {
    const auto s = human::string_attribute(a, a.getName());
    return s ? std::optional<nlohmann::json>(*s) : std::nullopt;
  }
  if (cls == H5T_INTEGER || cls == H5T_FLOAT || cls == H5T_ENUM) {
    if (n < 0 || n > (hssize_t(1) << 20)) return std::nullopt;  // a damaged or absurd attribute
    std::vector<double> v(static_cast<size_t>(n));
    if (!v.empty()) a.read(H5::PredType::NATIVE_DOUBLE, v.data());
    if (sp.getSimpleExtentNdims() == 0 && v.size() == 1) {
      if (cls == H5T_INTEGER && v[0] == double(int64_t(v[0]))) return nlohmann::json(int64_t(v[0]));
      return nlohmann::json(v[0]);
    }
    return nlohmann::json(v);
  }
  return std::nullopt;
}

}  // namespace

Result<H5Reader> H5Reader::open(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return not_found("file not found", {.path = path.string()});
  std::lock_guard lock(hdf5_mutex());
  H5::Exception::dontPrint();
  if (H5Fis_hdf5(path.c_str()) <= 0) return invalid_argument("not an HDF5 file", {.path = path.string()});
  std::unique_ptr<H5::H5File> file;
  try {
    file = std::make_unique<H5::H5File>(path.string(), H5F_ACC_RDONLY);
  } catch (const H5::Exception& e) {
    // a truncated or damaged file: HDF5 refuses it here (it may also pass H5Fis_hdf5)
    return io_error("cannot open HDF5 file (truncated or damaged?): " + h5_message(e), {.path = path.string()});
  }
  H5Reader r;
  r.impl_ = std::make_shared<Impl>();
  r.impl_->path = path.string();
  r.impl_->file = std::move(file);
  return r;
}

const std::string& H5Reader::path() const { return impl_->path; }

bool H5Reader::has_dataset(const std::string& name) const {
  std::lock_guard lock(hdf5_mutex());
  return object_type(impl_->file->getId(), name) == H5I_DATASET;
}

bool H5Reader::has_group(const std::string& name) const {
  std::lock_guard lock(hdf5_mutex());
  return object_type(impl_->file->getId(), name) == H5I_GROUP;
}

Result<std::vector<std::string>> H5Reader::children(const std::string& group) const {
  std::lock_guard lock(hdf5_mutex());
  const std::string g = clean(group);
  if (object_type(impl_->file->getId(), g) != H5I_GROUP)
    return not_found("missing group '" + g + "'", {.path = impl_->path, .field = g});
  try {
    H5::Group grp = impl_->file->openGroup(g.empty() ? "/" : g);
    std::vector<std::string> out;
    const hsize_t n = grp.getNumObjs();
    for (hsize_t i = 0; i < n; ++i) out.push_back(grp.getObjnameByIdx(i));
    return out;
  } catch (const H5::Exception& e) {
    return io_error("cannot list group '" + g + "': " + h5_message(e), {.path = impl_->path, .field = g});
  }
}

Result<std::vector<int64_t>> H5Reader::shape(const std::string& dataset) const {
  std::lock_guard lock(hdf5_mutex());
  const std::string d = clean(dataset);
  if (object_type(impl_->file->getId(), d) != H5I_DATASET)
    return not_found("missing dataset '" + d + "'", {.path = impl_->path, .field = d});
  try {
    const H5::DataSet ds = impl_->file->openDataSet(d);
    const H5::DataSpace sp = ds.getSpace();
    GALA_ASSIGN_OR_RETURN(const std::vector<hsize_t> dims, extent(sp, d, impl_->path));
    return std::vector<int64_t>(dims.begin(), dims.end());
  } catch (const H5::Exception& e) {
    return io_error("cannot read dataset '" + d + "': " + h5_message(e), {.path = impl_->path, .field = d});
  }
}

Result<H5Array> H5Reader::read(const std::string& dataset) const {
  std::lock_guard lock(hdf5_mutex());
  const std::string d = clean(dataset);
  if (object_type(impl_->file->getId(), d) != H5I_DATASET)
    return not_found("missing dataset '" + d + "'", {.path = impl_->path, .field = d});
  try {
    const H5::DataSet ds = impl_->file->openDataSet(d);
    const H5T_class_t cls = ds.getTypeClass();
    if (cls != H5T_INTEGER && cls != H5T_FLOAT) {
      const char* what = cls == H5T_STRING ? "string" : cls == H5T_COMPOUND ? "compound" : "non-numeric";
      return invalid_argument(fmt::format("dataset '{}' is not numeric ({} type)", d, what),
                              {.path = impl_->path, .field = d});
    }
    const H5::DataSpace sp = ds.getSpace();
    GALA_ASSIGN_OR_RETURN(const std::vector<hsize_t> dims, extent(sp, d, impl_->path));
    H5Array a;
    a.shape.assign(dims.begin(), dims.end());
    GALA_RETURN_IF_ERROR(human::check_readable_extent(ds.getId(), dims, d, impl_->path));
    size_t n = 1;
    for (hsize_t x : dims) n *= size_t(x);
    a.values.resize(n);
    if (n) ds.read(a.values.data(), H5::PredType::NATIVE_DOUBLE);
    return a;
  } catch (const H5::Exception& e) {
    return io_error("cannot read dataset '" + d + "': " + h5_message(e), {.path = impl_->path, .field = d});
  }
}

namespace {

/// The group or dataset at `name` ("" = root); object() is null when there is none.
struct OpenObject {
  std::optional<H5::Group> group;
  std::optional<H5::DataSet> dataset;
  OpenObject(H5::H5File& file, const std::string& name) {
    switch (object_type(file.getId(), name)) {
      case H5I_GROUP:
        group.emplace(file.openGroup(name.empty() ? "/" : name));
        break;
      case H5I_DATASET:
        dataset.emplace(file.openDataSet(name));
        break;
      default:
        break;
    }
  }
  H5::H5Object* object() {
    if (group) return &*group;
    if (dataset) return &*dataset;
    return nullptr;
  }
};

}  // namespace

std::optional<nlohmann::json> H5Reader::attribute(const std::string& object, const std::string& name) const {
  std::lock_guard lock(hdf5_mutex());
  try {
    OpenObject o(*impl_->file, clean(object));
    H5::H5Object* obj = o.object();
    if (!obj || !obj->attrExists(name)) return std::nullopt;
    return read_attribute(obj->openAttribute(name));
  } catch (const H5::Exception&) {
    return std::nullopt;
  }
}

nlohmann::json H5Reader::attributes(const std::string& object) const {
  nlohmann::json out = nlohmann::json::object();
  std::lock_guard lock(hdf5_mutex());
  try {
    OpenObject o(*impl_->file, clean(object));
    H5::H5Object* obj = o.object();
    if (!obj) return out;
    const int n = obj->getNumAttrs();
    for (int i = 0; i < n; ++i) {
      const H5::Attribute a = obj->openAttribute(unsigned(i));
      if (auto v = read_attribute(a)) out[a.getName()] = *v;
    }
  } catch (const H5::Exception&) {
  }
  return out;
}

}  // namespace gala::io
