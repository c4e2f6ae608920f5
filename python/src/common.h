// Shared declarations of the capture._core extension (python/src/*.cpp, docs/python.md).
#pragma once

#include <pybind11/pybind11.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "capture/v1/scenario.pb.h"
#include "scenario/scenario_io.h"

#include <optional>
#include <string>

namespace capture::py {

namespace pyb = pybind11;

/// A scenario (or URDF, sweep) that does not pass validation: every violation (field and rule, as
/// `capture-sim validate` prints them) and the message lines. Becomes capture.ScenarioError.
struct ScenarioInvalid : std::exception {
  std::vector<io::FieldError> violations;
  std::string message;  ///< the lines capture-sim prints, "\n"-joined
  const char* what() const noexcept override { return message.c_str(); }
};

/// A scenario argument: a dict, JSON text (starts with '{'), or a path (str or os.PathLike).
struct ScenarioSource {
  std::string text;  ///< the JSON text (read from the file for a path)
  std::string path;  ///< the path as given; empty for a dict or JSON text
};
ScenarioSource scenario_source(const pyb::handle& source);

/// Parses, resolves robot.urdf_file (the scenario's folder, then `robots` or the default library)
/// and validates like capture-sim run / validate. Throws ScenarioInvalid (bad JSON, urdf_file, rules)
/// or std::runtime_error (unreadable file). A path gives the name of the file to an unnamed scenario
/// (as capture-sim run does) when `name_from_path`.
v1::Scenario load_scenario(const ScenarioSource& src, const std::string& robots, bool name_from_path);

/// The `robots` argument of a binding ("" when None); ValueError if it cannot name a folder (a NUL byte).
inline std::string robots_arg(const std::optional<std::string>& robots) {
  if (robots && robots->find('\0') != std::string::npos) throw pyb::value_error("robots: a path cannot hold a NUL byte");
  return robots.value_or("");
}

void bind_model(pyb::module_& m);
void bind_simulate(pyb::module_& m);

}  // namespace capture::py
