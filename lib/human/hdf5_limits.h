// The rules every HDF5 reader of gala follows: the error stack is cleared once a failure
// is a Status, and the size rule applied before allocating a dataset's values
// (MANO model and sequence files here, the raw formats in io/hdf5_util.h): a damaged
// header can claim a shape far larger than the file, which would otherwise end in an
// allocation failure instead of an error naming the file and dataset.
#pragma once

#include <hdf5.h>

#include <fmt/format.h>

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.h"

namespace gala::human {

/// Frees the calling thread's HDF5 error stack after a failure has been turned into a
/// Status (HDF5 keeps the stack's strings until the thread's next call, or forever when the
/// thread ends first).
inline void clear_hdf5_errors() { H5Eclear2(H5E_DEFAULT); }

/// Ok when `dims` (the dataset's extent) can be read: its value count does not overflow
/// and, past 16 MiB, the file stores at least 1/1024 of the bytes it claims (no real
/// sensor data compresses further). Errors: invalid_argument naming path and dataset.
inline Status check_readable_extent(hid_t dataset, const std::vector<hsize_t>& dims, const std::string& name,
                                    const std::string& path) {
  uint64_t n = 1;
  for (const hsize_t x : dims)
    if (__builtin_mul_overflow(n, uint64_t(x), &n))
      return invalid_argument(fmt::format("dataset '{}' claims more values than can be addressed", name),
                              {.path = path, .field = name});
  const hid_t type = H5Dget_type(dataset);
  const uint64_t size = type >= 0 ? std::max<uint64_t>(H5Tget_size(type), 1) : 8;
  if (type >= 0) H5Tclose(type);
  uint64_t needed = 0;
  if (__builtin_mul_overflow(n, size, &needed))
    return invalid_argument(fmt::format("dataset '{}' claims more bytes than can be addressed", name),
                            {.path = path, .field = name});
  const uint64_t stored = H5Dget_storage_size(dataset);
  if (needed > (uint64_t(16) << 20) && needed / 1024 > stored)
    return invalid_argument(
        fmt::format("dataset '{}' claims {} bytes but the file stores {} bytes of it (damaged file?)", name, needed,
                    stored),
        {.path = path, .field = name});
  return Status::ok();
}

}  // namespace gala::human
