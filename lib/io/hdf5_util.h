// Small read-only HDF5 helper for the raw-format readers: numeric datasets as float64
// with their shape, attributes as JSON, group listings. Errors name the file and dataset.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"

namespace gala::io {

/// A numeric dataset read as float64, row-major, with its shape.
struct H5Array {
  std::vector<int64_t> shape;  ///< empty for a scalar dataset
  std::vector<double> values;  ///< product(shape) values

  /// First dimension (1 for a scalar).
  int64_t rows() const { return shape.empty() ? 1 : shape[0]; }
  /// Values per row: product of the trailing dimensions (1 for 1-D and scalar datasets).
  int64_t cols() const;
  double at(int64_t row, int64_t col) const { return values[size_t(row * cols() + col)]; }
};

/// "(219, 6)", "()" for a scalar: for messages.
std::string shape_string(const std::vector<int64_t>& shape);

/// A read-only HDF5 file. Copies share the open file. Thread-safe: every call (and the
/// final close) holds hdf5_mutex(), so readers in different threads never overlap in
/// the HDF5 library. Object names are paths from the root ("observation/robot_state/x").
class H5Reader {
 public:
  /// Opens `path` read-only. Errors: not_found (no such file), invalid_argument ("not an
  /// HDF5 file"), io_error (HDF5 refused to open it, with its message); path is set.
  static Result<H5Reader> open(const std::filesystem::path& path);

  const std::string& path() const;
  bool has_dataset(const std::string& name) const;
  bool has_group(const std::string& name) const;
  /// Names of the direct children of group `name` ("" or "/" = root), in HDF5's order
  /// (alphabetical). Errors: not_found when there is no such group.
  Result<std::vector<std::string>> children(const std::string& group) const;
  /// Shape of a dataset. Errors: not_found "missing dataset 'x'" (field = x).
  Result<std::vector<int64_t>> shape(const std::string& dataset) const;
  /// Reads a numeric dataset (any integer or float type) as float64. Errors: not_found
  /// "missing dataset 'x'", invalid_argument "dataset 'x' is not numeric (…)"; field = x.
  Result<H5Array> read(const std::string& dataset) const;
  /// One attribute of an object ("" = the root group) as JSON: string, number or array
  /// of numbers/strings; nullopt when absent or of a type this helper does not read.
  std::optional<nlohmann::json> attribute(const std::string& object, const std::string& name) const;
  /// Every readable attribute of an object ("" = the root group), by name.
  nlohmann::json attributes(const std::string& object) const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

/// The process-wide lock every H5Reader call holds. Hold it around any other direct
/// use of the HDF5 C++ API in a thread that may run alongside readers.
std::mutex& hdf5_mutex();

}  // namespace gala::io
