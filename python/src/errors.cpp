// gala::StatusError → the exception class of gala.errors for its code, carrying the
// Status's message and where (path, episode, frame, side, field) as attributes.
#include <nanobind/stl/string.h>

#include <exception>

#include "common.h"

namespace gala::py {

Side parse_side(std::string_view name) { return value(gala::parse_side(name)); }

namespace {

const char* code_name(StatusCode code) {
  switch (code) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid_argument";
    case StatusCode::kUsage: return "usage";
    case StatusCode::kNotFound: return "not_found";
    case StatusCode::kIoError: return "io_error";
    case StatusCode::kDataLoss: return "data_loss";
    case StatusCode::kUnsupported: return "unsupported";
    case StatusCode::kInternal: return "internal";
  }
  return "internal";
}

void translate(const std::exception_ptr& p, void*) {
  try {
    std::rethrow_exception(p);
  } catch (const StatusError& e) {
    const Status& s = e.status();
    const ErrorContext& w = s.where();
    nb::module_ errors = nb::module_::import_("gala.errors");
    nb::object cls = errors.attr("error_class")(code_name(s.code()));
    nb::object frame = w.frame ? nb::object(nb::int_(*w.frame)) : nb::none();
    nb::object side = w.side ? nb::object(nb::str(to_string(*w.side))) : nb::none();
    auto text = [](const std::string& t) { return t.empty() ? nb::none() : nb::object(nb::str(t.c_str())); };
    nb::object exc = cls(s.to_string(), nb::arg("code") = code_name(s.code()), nb::arg("message") = s.message(),
                         nb::arg("path") = text(w.path), nb::arg("episode") = text(w.episode),
                         nb::arg("frame") = frame, nb::arg("side") = side, nb::arg("field") = text(w.field));
    PyErr_SetObject(cls.ptr(), exc.ptr());
  }
}

}  // namespace

void bind_errors(nb::module_& m) { nb::register_exception_translator(translate); }

}  // namespace gala::py
