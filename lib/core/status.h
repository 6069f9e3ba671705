// Errors as values at library boundaries: a Status carries a code, a message and the
// location of the problem (path, episode, frame, side, field), and maps to exit codes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "core/side.h"

namespace gala {

/// What went wrong, coarsely; tools map it to exit codes with exit_code().
enum class StatusCode : uint8_t {
  kOk = 0,
  kInvalidArgument,  ///< bad input data or option value
  kUsage,            ///< bad command line (exit code 2)
  kNotFound,         ///< a file, key, episode or joint that does not exist
  kIoError,          ///< the operating system refused a read or write
  kDataLoss,         ///< a file is damaged: checksum, truncation, bad magic
  kUnsupported,      ///< a valid request this build or version cannot serve
  kInternal,         ///< a bug in gala
};

/// Where a problem is; every part is optional and printed only when set.
struct ErrorContext {
  std::string path;              ///< file or folder
  std::string episode;           ///< episode id
  std::optional<int64_t> frame;  ///< frame index within the episode
  std::optional<Side> side;
  std::string field;  ///< array, key or header field

  bool empty() const;
  /// "path, episode E, frame F, side right, field X" (only the parts that are set).
  std::string to_string() const;
};

/// A success or an error with context. Cheap to copy when ok.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message, ErrorContext where = {});

  static Status ok() { return {}; }
  bool is_ok() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  const ErrorContext& where() const { return where_; }

  /// Adds location parts that are not yet set (inner context wins).
  Status& with(const ErrorContext& outer);
  Status& with_path(std::string path);
  Status& with_episode(std::string episode);
  Status& with_frame(int64_t frame);
  Status& with_side(Side side);
  Status& with_field(std::string field);

  /// "<message>, <where>" in the house style (lowercase, no trailing period).
  std::string to_string() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
  ErrorContext where_;
};

Status invalid_argument(std::string message, ErrorContext where = {});
Status usage_error(std::string message);
Status not_found(std::string message, ErrorContext where = {});
Status io_error(std::string message, ErrorContext where = {});
Status data_loss(std::string message, ErrorContext where = {});
Status unsupported(std::string message, ErrorContext where = {});
Status internal_error(std::string message, ErrorContext where = {});

/// Tool exit code for a status: 0 ok, 2 usage, 1 anything else.
int exit_code(const Status& status);

class StatusError;

/// A value or the Status that explains why there is none. As with Abseil's StatusOr, a
/// Result built from an OK Status holds an internal error (a Result always explains the
/// absence of its value), and value() on an error throws StatusError carrying that
/// Status. There is no conversion to bool (it would be ambiguous for Result<bool>):
/// test is_ok().
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT: implicit by design
  Result(Status status);                     // NOLINT: implicit by design

  bool is_ok() const { return v_.index() == 0; }
  const Status& status() const {
    static const Status kOk;
    return is_ok() ? kOk : std::get<1>(v_);
  }
  T& value() & {
    check_ok();
    return std::get<0>(v_);
  }
  const T& value() const& {
    check_ok();
    return std::get<0>(v_);
  }
  T&& value() && {
    check_ok();
    return std::get<0>(std::move(v_));
  }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  void check_ok() const;

  std::variant<T, Status> v_;
};

/// Thrown only by value_or_throw(); tools catch it at the top of main.
class StatusError : public std::exception {
 public:
  explicit StatusError(Status s) : status_(std::move(s)), what_(status_.to_string()) {}
  const char* what() const noexcept override { return what_.c_str(); }
  const Status& status() const { return status_; }

 private:
  Status status_;
  std::string what_;
};

template <typename T>
Result<T>::Result(Status status) : v_(std::move(status)) {
  if (std::get<1>(v_).is_ok()) v_ = internal_error("a Result was built from an OK status");
}

template <typename T>
void Result<T>::check_ok() const {
  if (!is_ok()) throw StatusError(std::get<1>(v_));
}

template <typename T>
T value_or_throw(Result<T> r) {
  if (!r.is_ok()) throw StatusError(r.status());
  return std::move(r).value();
}
inline void throw_if_error(const Status& s) {
  if (!s.is_ok()) throw StatusError(s);
}

}  // namespace gala

#define GALA_CONCAT_INNER_(a, b) a##b
#define GALA_CONCAT_(a, b) GALA_CONCAT_INNER_(a, b)

/// Returns the Status from the enclosing function when `expr` is an error.
#define GALA_RETURN_IF_ERROR(expr)                  \
  do {                                              \
    ::gala::Status gala_status_ = (expr);           \
    if (!gala_status_.is_ok()) return gala_status_; \
  } while (0)

/// `GALA_ASSIGN_OR_RETURN(auto x, f())`: unwraps a Result or returns its Status.
#define GALA_ASSIGN_OR_RETURN(lhs, expr) GALA_ASSIGN_OR_RETURN_IMPL_(GALA_CONCAT_(gala_result_, __LINE__), lhs, expr)
#define GALA_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                                \
  if (!tmp.is_ok()) return tmp.status();            \
  lhs = std::move(tmp).value()
