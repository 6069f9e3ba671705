// Status formatting and the status → exit code mapping.
#include "core/status.h"

namespace gala {

bool ErrorContext::empty() const { return path.empty() && episode.empty() && !frame && !side && field.empty(); }

std::string ErrorContext::to_string() const {
  std::string out;
  auto add = [&out](const std::string& part) {
    if (!out.empty()) out += ", ";
    out += part;
  };
  if (!path.empty()) add(path);
  if (!episode.empty()) add("episode " + episode);
  if (frame) add("frame " + std::to_string(*frame));
  if (side) add("side " + std::string(gala::to_string(*side)));
  if (!field.empty()) add("field " + field);
  return out;
}

Status::Status(StatusCode code, std::string message, ErrorContext where)
    : code_(code), message_(std::move(message)), where_(std::move(where)) {}

Status& Status::with(const ErrorContext& outer) {
  if (where_.path.empty()) where_.path = outer.path;
  if (where_.episode.empty()) where_.episode = outer.episode;
  if (!where_.frame) where_.frame = outer.frame;
  if (!where_.side) where_.side = outer.side;
  if (where_.field.empty()) where_.field = outer.field;
  return *this;
}
Status& Status::with_path(std::string path) { return with(ErrorContext{.path = std::move(path)}); }
Status& Status::with_episode(std::string episode) { return with(ErrorContext{.episode = std::move(episode)}); }
Status& Status::with_frame(int64_t frame) { return with(ErrorContext{.frame = frame}); }
Status& Status::with_side(Side side) { return with(ErrorContext{.side = side}); }
Status& Status::with_field(std::string field) { return with(ErrorContext{.field = std::move(field)}); }

std::string Status::to_string() const {
  if (is_ok()) return "ok";
  std::string out = message_;
  if (!where_.empty()) out += ", " + where_.to_string();
  return out;
}

Status invalid_argument(std::string m, ErrorContext w) {
  return {StatusCode::kInvalidArgument, std::move(m), std::move(w)};
}
Status usage_error(std::string m) { return {StatusCode::kUsage, std::move(m)}; }
Status not_found(std::string m, ErrorContext w) { return {StatusCode::kNotFound, std::move(m), std::move(w)}; }
Status io_error(std::string m, ErrorContext w) { return {StatusCode::kIoError, std::move(m), std::move(w)}; }
Status data_loss(std::string m, ErrorContext w) { return {StatusCode::kDataLoss, std::move(m), std::move(w)}; }
Status unsupported(std::string m, ErrorContext w) { return {StatusCode::kUnsupported, std::move(m), std::move(w)}; }
Status internal_error(std::string m, ErrorContext w) { return {StatusCode::kInternal, std::move(m), std::move(w)}; }

int exit_code(const Status& s) {
  if (s.is_ok()) return 0;
  return s.code() == StatusCode::kUsage ? 2 : 1;
}

}  // namespace gala
