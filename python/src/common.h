// Shared helpers of the gala._gala extension: errors as exceptions, sides by name, and
// numpy arrays that view memory a C++ object owns (kept alive by the array).
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <initializer_list>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/side.h"
#include "core/status.h"

namespace gala::shard {
class Dataset;
}

namespace gala::py {

namespace nb = nanobind;

/// A read-only numpy array of any dtype (the dtype is given when it is made).
using Array = nb::ndarray<nb::numpy, nb::ro>;

/// Throws the Status as gala::StatusError, which the module turns into the gala.errors
/// exception of its code (errors.cpp).
inline void check(const Status& s) { throw_if_error(s); }
template <typename T>
T value(Result<T> r) {
  return value_or_throw(std::move(r));
}

/// "left" or "right"; anything else is an invalid_argument naming the value.
Side parse_side(std::string_view name);

/// A capsule that keeps `keep` (a shared_ptr) alive for as long as an array views it.
template <typename T>
nb::capsule keep_alive(std::shared_ptr<T> keep) {
  auto* p = new std::shared_ptr<T>(std::move(keep));
  return nb::capsule(p, [](void* q) noexcept { delete static_cast<std::shared_ptr<T>*>(q); });
}

/// A read-only C-contiguous view of `data` with `shape`, owned by `owner`.
template <typename T>
Array view(const T* data, std::initializer_list<size_t> shape, nb::handle owner) {
  return Array(data, shape, owner, {}, nb::dtype<T>());
}

/// The float16 dtype (numpy "float16").
inline nb::dlpack::dtype float16_dtype() { return {uint8_t(nb::dlpack::dtype_code::Float), 16, 1}; }

/// A writable array that owns `values` (results computed per call); `dtype` differs from
/// T only for bool arrays kept as bytes (std::vector<bool> has no data()).
template <typename T>
nb::ndarray<nb::numpy> owned_array(std::vector<T> values, std::initializer_list<size_t> shape,
                                   nb::dlpack::dtype dtype = nb::dtype<T>()) {
  auto* v = new std::vector<T>(std::move(values));
  nb::capsule owner(v, [](void* p) noexcept { delete static_cast<std::vector<T>*>(p); });
  return nb::ndarray<nb::numpy>(v->data(), shape, owner, {}, dtype);
}

/// The C++ dataset of a gala._gala.Dataset object (dataset.cpp).
const shard::Dataset& dataset_of(nb::handle dataset);

void bind_errors(nb::module_& m);
void bind_dataset(nb::module_& m);
void bind_pairs(nb::module_& m);
void bind_embodiment(nb::module_& m);
void bind_mano(nb::module_& m);

}  // namespace gala::py
