// Scratch files, seed writing and a small HDF5 writer for the fuzz harnesses.
#include "fuzz_util.h"

#include <hdf5.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <fstream>

namespace gala::fuzz {

namespace fs = std::filesystem;

namespace {
struct Scratch {
  fs::path dir;
  Scratch() {
    std::error_code ec;
    const fs::path base = fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
    dir = base / ("gala-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(dir, ec);
    // a run that libFuzzer ended (crash, timeout, -max_total_time) exits without running
    // this destructor: the folders of processes that no longer exist go now
    for (const fs::directory_entry& e : fs::directory_iterator(base, ec)) {
      const std::string name = e.path().filename().string();
      if (name.rfind("gala-fuzz-", 0) != 0) continue;
      char* end = nullptr;
      const long pid = std::strtol(name.c_str() + 10, &end, 10);
      if (end != nullptr && *end == '\0' && pid > 0 && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH)
        fs::remove_all(e.path(), ec);
    }
    fs::create_directories(dir);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};
}  // namespace

const fs::path& scratch() {
  static Scratch s;
  return s.dir;
}

std::string write_scratch(const std::string& name, const uint8_t* data, size_t size) {
  const fs::path p = scratch() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return p.string();
}

void write_seed(const fs::path& dir, const std::string& name, std::string_view bytes) {
  fs::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size()));
}

fs::path source_dir() { return GALA_SOURCE_DIR; }

void write_h5(const fs::path& path, const std::map<std::string, H5Data>& datasets,
              const std::map<std::string, std::string>& string_attributes) {
  // seeds are written before any input runs: no reader shares the HDF5 library yet
  fs::create_directories(path.parent_path());
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  for (const auto& [name, d] : datasets) {
    std::vector<hsize_t> dims(d.shape.begin(), d.shape.end());
    const hid_t sp = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_obj_track_times(dcpl, 0);  // no time stamps: the same seed bytes on every run
    const hid_t ds =
        H5Dcreate2(f, name.c_str(), d.integer ? H5T_STD_I64LE : H5T_IEEE_F64LE, sp, lcpl, dcpl, H5P_DEFAULT);
    H5Pclose(dcpl);
    if (d.integer) {
      std::vector<int64_t> v(d.values.begin(), d.values.end());
      H5Dwrite(ds, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    } else {
      H5Dwrite(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, d.values.data());
    }
    H5Dclose(ds);
    H5Sclose(sp);
  }
  for (const auto& [name, value] : string_attributes) {
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    const hid_t sp = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(f, name.c_str(), t, sp, H5P_DEFAULT, H5P_DEFAULT);
    const char* c = value.c_str();
    H5Awrite(a, t, &c);
    H5Aclose(a);
    H5Sclose(sp);
    H5Tclose(t);
  }
  H5Pclose(lcpl);
  H5Fclose(f);
}

}  // namespace gala::fuzz
