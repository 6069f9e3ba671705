// The rules every HDF5 reader of gala follows: the error stack is cleared once a failure
// is a Status, and the size rule applied before allocating a dataset's values
// (MANO model and sequence files here, the raw formats in io/hdf5_util.h): a damaged
// header can claim a shape far larger than the file, which would otherwise end in an
// allocation failure instead of an error naming the file and dataset. String attributes
// are read through read_string_attribute, never H5Cpp's std::string read.
#pragma once

#include <H5Cpp.h>
#include <hdf5.h>

#include <fmt/format.h>

#include <cstdint>
#include <optional>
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

/// What read_string_attribute found.
enum class StringAttribute { read, not_one_string, unreadable };

/// Reads an attribute holding one string, fixed- or variable-length, into `out` (trailing
/// NULs dropped). A variable-length string stored as a null pointer, which HDF5 allows and
/// which H5Cpp's std::string read hands to strlen, reads as "". A fixed-length string
/// whose header claims more than 1 MiB, and any HDF5 failure (a damaged file), is
/// `unreadable`; an attribute of another class or with several values is `not_one_string`.
inline StringAttribute read_string_attribute(hid_t attribute, std::string& out) {
  out.clear();
  const hid_t type = H5Aget_type(attribute);
  if (type < 0) return StringAttribute::unreadable;
  const hid_t space = H5Aget_space(attribute);
  auto done = [&](StringAttribute r) {
    if (space >= 0) H5Sclose(space);
    H5Tclose(type);
    return r;
  };
  if (space < 0) return done(StringAttribute::unreadable);
  if (H5Tget_class(type) != H5T_STRING || H5Sget_simple_extent_npoints(space) != 1)
    return done(StringAttribute::not_one_string);
  const htri_t variable = H5Tis_variable_str(type);
  if (variable < 0) return done(StringAttribute::unreadable);
  if (variable > 0) {
    const hid_t memory = H5Tcopy(H5T_C_S1);
    if (memory < 0) return done(StringAttribute::unreadable);
    H5Tset_size(memory, H5T_VARIABLE);
    H5Tset_cset(memory, H5Tget_cset(type));
    char* value = nullptr;
    const herr_t r = H5Aread(attribute, memory, &value);
    H5Tclose(memory);
    if (r < 0) return done(StringAttribute::unreadable);
    if (value != nullptr) {
      out = value;
      H5free_memory(value);
    }
  } else {
    const size_t size = H5Tget_size(type);
    if (size == 0 || size > (size_t(1) << 20)) return done(StringAttribute::unreadable);
    out.assign(size, '\0');
    if (H5Aread(attribute, type, out.data()) < 0) return done(StringAttribute::unreadable);
  }
  while (!out.empty() && out.back() == '\0') out.pop_back();
  return done(StringAttribute::read);
}

/// read_string_attribute for the H5Cpp readers: the string, or nullopt when the attribute
/// is not one string; an unreadable one is thrown as H5::AttributeIException, which the
/// readers turn into an error naming the file.
inline std::optional<std::string> string_attribute(const H5::Attribute& attribute, const std::string& name) {
  std::string s;
  switch (read_string_attribute(attribute.getId(), s)) {
    case StringAttribute::read: return s;
    case StringAttribute::not_one_string: return std::nullopt;
    case StringAttribute::unreadable: break;
  }
  throw H5::AttributeIException("string_attribute", "string attribute '" + name + "' cannot be read (damaged file?)");
}

}  // namespace gala::human
