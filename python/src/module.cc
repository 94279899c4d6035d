// The extension module pchekov._pchekov: errors, logging, and the parts of the API
// (docs/python.md). The package python/pchekov/ re-exports it.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <algorithm>

#include "common.h"
#include "pchekov/error.h"

namespace pchekov::python {
namespace {

void SetLogLevel(const std::string& level) {
  static const std::vector<std::string> levels = {"trace", "debug", "info", "warn",
                                                  "error", "critical", "off"};
  if (std::find(levels.begin(), levels.end(), level) == levels.end()) {
    throw Error("set_log_level: level must be trace, debug, info, warn, error, critical or off, "
                "got '" + level + "'");
  }
  spdlog::set_level(spdlog::level::from_str(level));
}

}  // namespace
}  // namespace pchekov::python

PYBIND11_MODULE(_pchekov, m) {
  namespace py = pybind11;
  using namespace pchekov::python;
  m.doc() = "pchekov's C++ library in Python (docs/python.md)";
#ifdef PCHEKOV_VERSION
  m.attr("__version__") = PCHEKOV_VERSION;
#endif

  // pchekov::Error -> pchekov.Error (a ValueError) with the library's one-line message;
  // pchekov::Stopped (a time limit without a partial answer) -> pchekov.Stopped. The later
  // registration is tried first.
  static py::exception<pchekov::Error> error(m, "Error", PyExc_ValueError);
  static py::exception<pchekov::Stopped> stopped(m, "Stopped", error.ptr());
  error.attr("__module__") = "pchekov";  // tracebacks say pchekov.Error
  stopped.attr("__module__") = "pchekov";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const pchekov::Stopped& e) {
      PyErr_SetString(stopped.ptr(), e.what());
    } catch (const pchekov::Error& e) {
      PyErr_SetString(error.ptr(), e.what());
    }
  });

  // the library logs through spdlog: to stderr, at warn unless set_log_level says otherwise (as
  // the CLI's --log-level)
  if (!spdlog::get("pchekov")) {
    spdlog::set_default_logger(spdlog::stderr_color_mt("pchekov"));
    spdlog::set_pattern("[%H:%M:%S.%e] %^%l%$ %v");
  }
  spdlog::set_level(spdlog::level::warn);
  m.def("set_log_level", &SetLogLevel, py::arg("level"),
        "The library's log level: trace, debug, info, warn (the default), error, critical or "
        "off.");

  RegisterModel(m);
  RegisterPlanning(m);
  RegisterExecution(m);
  RegisterRender(m);
}
