// A small HDF5 writer for the synthetic raw files: groups made on the way, float64 /
// float32 / int64 / uint8 datasets, string attributes, and no object timestamps, so the
// same values give the same bytes (HDF5 records creation times by default).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"

namespace gala::synth {

class H5Writer {
 public:
  /// Creates (truncates) `path`. Errors: io_error naming the path.
  static Result<H5Writer> create(const std::string& path);
  H5Writer(H5Writer&& other) noexcept;
  H5Writer& operator=(H5Writer&&) = delete;
  ~H5Writer();

  /// A dataset at `name` ("a/b/c": groups a and a/b are created as needed) of `dims`.
  /// Errors: io_error naming the path and the dataset (field).
  Status f64(const std::string& name, const std::vector<uint64_t>& dims, const std::vector<double>& values);
  Status f32(const std::string& name, const std::vector<uint64_t>& dims, const std::vector<float>& values);
  Status i64(const std::string& name, const std::vector<uint64_t>& dims, const std::vector<int64_t>& values);
  /// A string attribute of the root group.
  Status attribute(const std::string& name, const std::string& value);
  /// Flushes and closes the file. Errors: io_error.
  Status close();

 private:
  H5Writer(std::string path, int64_t file);
  Status put(const std::string& name, const std::vector<uint64_t>& dims, int64_t file_type, int64_t mem_type,
             const void* data, size_t count);
  int64_t group_for(const std::string& name);

  std::string path_;
  int64_t file_ = -1;
};

}  // namespace gala::synth
