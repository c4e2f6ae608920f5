// libFuzzer: the gnuplot script generator (client/plot_script.h) with any
// labels. The invariant: no data byte reaches gnuplot as program text. Each
// script is compared with the script of neutral labels (markers such as
// <<L0>>): outside single-quoted literals they must be byte-identical, every
// literal must close on its line with no control character, and each literal
// must decode to the neutral one with its markers replaced by the data. A
// label with a control character must be refused, naming its field.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstdint>
#include <string>
#include <vector>

#include "plot_script.h"

using capture::plot::Script;
using capture::plot::ScriptRun;

namespace {

/// The program text with every literal replaced by 'S', and the decoded literals.
/// Traps on a literal that does not close on its line or holds a control character.
std::string skeleton(const std::string& text, std::vector<std::string>& literals) {
  std::string sk;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c != '\'') {
      if (c == '`' || c == '"' || c == '@') __builtin_trap();  // never in program text
      sk += c;
      continue;
    }
    std::string lit;
    for (++i;; ++i) {
      if (i >= text.size()) __builtin_trap();
      const auto b = static_cast<unsigned char>(text[i]);
      if (b < 0x20 || b == 0x7f) __builtin_trap();
      if (text[i] == '\'') {
        if (i + 1 < text.size() && text[i + 1] == '\'') {
          lit += '\'';
          ++i;
          continue;
        }
        break;
      }
      lit += text[i];
    }
    literals.push_back(lit);
    sk += "'S'";
  }
  return sk;
}

bool has_control(const std::string& s) {
  for (unsigned char c : s)
    if (c < 0x20 || c == 0x7f) return true;
  return false;
}

/// `neutral` with each marker <<Xk>> replaced by the field it stands for.
std::string substitute(const std::string& neutral, const std::vector<ScriptRun>& data) {
  std::string out;
  for (std::size_t i = 0; i < neutral.size();) {
    const std::size_t end = neutral.compare(i, 2, "<<") == 0 ? neutral.find(">>", i) : std::string::npos;
    if (end == std::string::npos) {
      out += neutral[i++];
      continue;
    }
    const std::string tag = neutral.substr(i + 2, end - i - 2);  // e.g. L0, M1, J0.3 (run 0's joint 3)
    std::size_t at = 0;
    const ScriptRun& r = data.at(std::stoul(tag.substr(1), &at));
    out += tag[0] == 'L'   ? r.label
           : tag[0] == 'M' ? r.method
           : tag[0] == 'J' ? r.joint_names.at(std::stoul(tag.substr(2 + at)))
                           : r.solver;
    i = end + 2;
  }
  return out;
}

void compare(const Script& data, const Script& neutral, const std::vector<ScriptRun>& runs) {
  std::vector<std::string> ld, ln;
  if (data.name != neutral.name || skeleton(data.text, ld) != skeleton(neutral.text, ln) || ld.size() != ln.size())
    __builtin_trap();
  for (std::size_t i = 0; i < ld.size(); ++i)
    if (ld[i] != substitute(ln[i], runs)) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* bytes, std::size_t size) {
  FuzzedDataProvider in(bytes, size);
  const int links = in.ConsumeIntegralInRange(1, 12);
  const std::size_t n = in.ConsumeIntegralInRange<std::size_t>(1, 4);
  const double t_capture = in.ConsumeBool() ? in.ConsumeFloatingPoint<double>() : -1;
  const bool spatial = in.ConsumeBool(), pose = in.ConsumeBool();  // the spatial scripts
  std::vector<ScriptRun> runs(n), neutral(n);
  bool labels_ok = true;
  for (std::size_t i = 0; i < n; ++i) {
    ScriptRun& r = runs[i];
    r.label = in.ConsumeRandomLengthString(80);
    r.method = in.ConsumeRandomLengthString(40);
    r.solver = in.ConsumeRandomLengthString(40);
    r.links = links;
    r.capture_time = t_capture;
    r.columns = spatial ? capture::plot::spatial_required_columns(links, pose) : capture::plot::required_columns(links);
    r.spatial = spatial;
    r.pose = pose;
    r.has_target = in.ConsumeBool();
    if (spatial)
      for (int j = 0; j < links; ++j) r.joint_names.push_back(in.ConsumeRandomLengthString(20));
    labels_ok = labels_ok && !has_control(r.label);
    neutral[i] = r;
    for (std::size_t j = 0; j < r.joint_names.size(); ++j)
      neutral[i].joint_names[j] = "<<J" + std::to_string(i) + "." + std::to_string(j) + ">>";
    neutral[i].label = "<<L" + std::to_string(i) + ">>";
    neutral[i].method = "<<M" + std::to_string(i) + ">>";
    neutral[i].solver = "<<S" + std::to_string(i) + ">>";
  }
  std::string error;
  std::vector<Script> scripts, nscripts;
  Script cmp, ncmp;
  if (!capture::plot::run_scripts(neutral[0], nscripts, error) || !capture::plot::comparison_script(neutral, ncmp, error))
    __builtin_trap();

  // One run's figures: refused exactly when one of its three fields holds a control character.
  const ScriptRun& r0 = runs[0];
  bool run_ok = !has_control(r0.label) && !has_control(r0.method) && !has_control(r0.solver);
  for (const auto& j : r0.joint_names) run_ok = run_ok && !has_control(j);
  error.clear();
  if (capture::plot::run_scripts(r0, scripts, error) != run_ok) __builtin_trap();
  if (!run_ok && error.find("result folder name") == std::string::npos && error.find("summary.method") == std::string::npos &&
      error.find("summary.solver") == std::string::npos && error.find("summary.joint_names") == std::string::npos)
    __builtin_trap();
  if (run_ok) {
    if (scripts.size() != nscripts.size()) __builtin_trap();
    for (std::size_t i = 0; i < scripts.size(); ++i) compare(scripts[i], nscripts[i], runs);
  }
  // The comparison shows the folder names only.
  error.clear();
  if (capture::plot::comparison_script(runs, cmp, error) != labels_ok) __builtin_trap();
  if (!labels_ok && error.find("result folder name") == std::string::npos) __builtin_trap();
  if (labels_ok) compare(cmp, ncmp, runs);
  return 0;
}
