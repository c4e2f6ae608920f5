#include "plot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/planar/kinematics.h"
#include "core/spatial/dynamics.h"
#include "core/spatial/scenario.h"
#include "plot_script.h"
#include "scenario/scenario_io.h"
#include "scenario/sweep.h"

extern char** environ;

namespace capture::plot {
namespace fs = std::filesystem;

int RunFiles::col(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i] == name) return static_cast<int>(i);
  return -1;
}

bool load_run(const std::string& dir, RunFiles& out, std::string& error) {
  std::error_code ec;
  fs::path abs = fs::absolute(dir, ec).lexically_normal();  // "runs/x/", "runs/x/.." name their folder
  if (abs.filename().empty()) abs = abs.parent_path();
  out.label = abs.filename().string();
  std::string text;
  const std::string csv = (fs::path(dir) / "trajectory.csv").string();
  if (!io::read_file(csv, text, error, io::kMaxResultFileBytes)) return false;
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) {
    error = csv + ": empty";
    return false;
  }
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) out.columns.push_back(c);
  while (std::getline(in, line)) {
    std::vector<double> row;
    row.reserve(out.columns.size());
    const char* p = line.c_str();
    while (*p) {
      char* end = nullptr;
      row.push_back(std::strtod(p, &end));
      p = *end == ',' ? end + 1 : end;
      if (end == p && *p) break;
    }
    if (row.size() != out.columns.size()) {
      error = csv + ": row " + std::to_string(out.rows.size() + 2) + " has " + std::to_string(row.size()) + " fields, the header " +
              std::to_string(out.columns.size());
      return false;
    }
    out.rows.push_back(std::move(row));
  }
  if (out.rows.empty()) {
    error = csv + ": no rows";
    return false;
  }
  const std::string sj = (fs::path(dir) / "summary.json").string();
  if (!io::read_file(sj, text, error) || !io::parse_summary_json(text, out.summary, error)) {
    error = sj + ": " + error;
    return false;
  }
  const std::string scj = (fs::path(dir) / "scenario.json").string();
  io::FieldError fe;
  if (!io::read_file(scj, text, error)) return false;
  if (!io::parse_scenario_json(text, out.scenario, fe)) {
    error = scj + ": " + fe.to_string();
    return false;
  }
  if (out.spatial() != io::is_spatial(out.scenario)) {
    error = dir + ": summary.json says trajectory_format '" + out.summary.trajectory_format() + "' but scenario.json holds " +
            (out.spatial() ? "a planar robot" : "a URDF robot");
    return false;
  }
  return true;
}

namespace {

/// Runs `gnuplot NAME.gp` with `dir` as its working folder (the scripts name every file relative to it).
bool run_gnuplot(const fs::path& dir, const std::string& script, std::string& error) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addchdir_np(&fa, dir.c_str());
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid;
  std::string s = script;
  char arg0[] = "gnuplot";
  char* argv[] = {arg0, s.data(), nullptr};
  const int rc = posix_spawnp(&pid, "gnuplot", &fa, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    error = "cannot run gnuplot in " + dir.string() + ": " + std::strerror(rc) + " (Debian package gnuplot-nox)";
    return false;
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    error = "gnuplot failed on " + (dir / s).string();
    return false;
  }
  return true;
}

/// A file the plotter writes in the figure folder: a symbolic link there (a copied result
/// folder may hold one) is removed, never written through; anything else that is not a
/// regular file is an error.
bool replaceable(const fs::path& file, std::string& error) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(file, ec);
  if (st.type() == fs::file_type::symlink) {
    if (!fs::remove(file, ec)) {
      error = "cannot remove the link " + file.string() + ": " + ec.message();
      return false;
    }
    return true;
  }
  if (st.type() == fs::file_type::not_found || st.type() == fs::file_type::regular) return true;
  error = file.string() + " is in the way (not a regular file): the plotter writes there";
  return false;
}

/// Writes dir/NAME.gp and runs it there (it writes NAME.png and NAME.svg).
bool render(const fs::path& dir, const Script& script, std::string& error) {
  const fs::path file = dir / (script.name + ".gp");
  for (const char* ext : {".gp", ".png", ".svg"})
    if (!replaceable(dir / (script.name + ext), error)) return false;
  std::ofstream f(file);
  f << script.text;
  f.close();
  if (!f) {
    error = "cannot write " + file.string();
    return false;
  }
  return run_gnuplot(dir, script.name + ".gp", error);
}

/// The number of moving joints of a spatial trajectory.csv header: q1..qn.
int header_joints(const RunFiles& run) {
  int n = 0;
  while (run.col("q" + std::to_string(n + 1)) >= 0) ++n;
  return n;
}

ScriptRun script_run(const RunFiles& run) {
  ScriptRun s;
  if (run.spatial()) {
    s.spatial = true;
    s.links = header_joints(run);
    s.pose = run.col("err_rot") >= 0 && run.col("err_wrot") >= 0;
    s.has_target = run.scenario.capture().method() != v1::Capture::OPEN_LOOP;
    s.grasp = run.col("grasp_fx") >= 0 && run.col("grasp_tx") >= 0;
    s.joint_names.assign(run.summary.joint_names().begin(), run.summary.joint_names().end());
  }
  s.label = run.label;
  s.method = run.summary.method();
  s.solver = run.summary.solver();
  s.columns = run.columns;
  if (!s.spatial) s.links = run.scenario.robot().links_size();
  s.capture_time = run.summary.captured() ? run.summary.capture_time() : -1;
  return s;
}

/// The run's rows as gnuplot reads them (a copy beside the figures), under a fixed name.
bool write_data(const RunFiles& run, const fs::path& csv, std::string& error) {
  if (!replaceable(csv, error)) return false;
  std::ofstream f(csv);
  for (std::size_t i = 0; i < run.columns.size(); ++i) f << (i ? "," : "") << run.columns[i];
  f << "\n";
  std::string line;
  for (const auto& r : run.rows) {
    line.clear();
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (i) line += ',';
      io::append_double(line, r[i]);
    }
    f << line << "\n";
  }
  f.close();
  if (!f) error = "cannot write " + csv.string();
  return static_cast<bool>(f);
}

bool make_dir(const fs::path& dir, std::string& error) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) error = "cannot create " + dir.string() + ": " + ec.message();
  return !ec;
}


/// A spatial run with the plotter's columns appended (plot_script.h): the base attitude error
/// against the first row's attitude and |T|; a grasp run also |f| and |moment| of the grasp
/// wrench. The figures and the comparison read this copy.
RunFiles with_derived_columns(const RunFiles& run) {
  RunFiles d = run;
  d.columns.push_back(kAttitudeErrorColumn);
  d.columns.push_back(kMomentNormColumn);
  const int qw = run.col("base_qw"), tx = run.col("reaction_tx");
  const int gf = run.col("grasp_fx"), gt = run.col("grasp_tx");
  const bool grasp = gf >= 0 && gt >= 0;
  if (grasp) {
    d.columns.push_back(kGraspForceNormColumn);
    d.columns.push_back(kGraspTorqueNormColumn);
  }
  if (qw < 0 || tx < 0) return d;  // run_scripts names the missing column
  const auto quat = [&](const std::vector<double>& r) { return Eigen::Quaterniond(r[qw], r[qw + 1], r[qw + 2], r[qw + 3]); };
  const auto norm3 = [](const std::vector<double>& r, int at) { return Eigen::Vector3d(r[at], r[at + 1], r[at + 2]).norm(); };
  const Eigen::Quaterniond q0inv = quat(run.rows[0]).conjugate();
  for (auto& r : d.rows) {
    const Eigen::Quaterniond e = q0inv * quat(r);  // unit within round-off (the CSV's quaternion is normalised)
    r.push_back(2.0 * std::atan2(e.vec().norm(), std::abs(e.w())));
    r.push_back(norm3(r, tx));
    if (grasp) {
      r.push_back(norm3(r, gf));
      r.push_back(norm3(r, gt));
    }
  }
  return d;
}

/// Box half extents [m] of the uniform box with the base's mass and principal moments
/// (the diagonal of I_com, body axes); at least 5 cm each.
Eigen::Vector3d base_half_extents(const spatial::BodyInertia& b) {
  const Eigen::Vector3d I = b.I_com.diagonal();
  Eigen::Vector3d h;
  for (int a = 0; a < 3; ++a) {
    const double sq = b.mass > 0 ? 6.0 * (I.sum() - 2.0 * I[a]) / b.mass : 0.0;  // (2h)^2 = 6 (I_b + I_c - I_a) / m
    h[a] = std::max(0.05, 0.5 * std::sqrt(std::max(0.0, sq)));
  }
  return h;
}

/// One arm.dat row: a segment from a to b, x0,y0,z0,x1,y1,z1 [m], world.
void put_segment(std::ostream& f, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  std::string line;
  for (int i = 0; i < 6; ++i) {
    if (i) line += ',';
    io::append_double(line, i < 3 ? a[i] : b[i - 3]);
  }
  f << line << "\n";
}

/// arm.dat of a spatial run (layout: plot_script.h kSpatialArmIndexes), from the URDF of
/// scenario.json through the core's forward kinematics at each strobe row's q.
bool write_spatial_arm(const RunFiles& run, const fs::path& arm, std::string& error) {
  spatial::SpatialScenario sc;
  try {
    sc = io::to_spatial(run.scenario);
  } catch (const std::exception& e) {
    error = run.label + "/scenario.json: " + e.what();
    return false;
  }
  const spatial::SpatialModel& m = sc.model;
  const int n = m.n;
  if (header_joints(run) != n) {
    error = run.label + "/trajectory.csv: " + std::to_string(header_joints(run)) + " joint columns q1.., the URDF of scenario.json " +
            std::to_string(n) + " moving joints";
    return false;
  }
  const int cp = run.col("base_x"), cq = run.col("base_qw"), cj = run.col("q1"), ct = run.col("t");
  if (cp < 0 || cq < 0 || ct < 0 || (n > 0 && cj < 0)) {
    error = run.label + "/trajectory.csv: no column base_x, base_qw or q1";
    return false;
  }
  if (!replaceable(arm, error)) return false;
  spatial::SpatialWorkspace ws(m);
  const spatial::Frame& ee = m.frames[static_cast<std::size_t>(sc.ee_frame)];
  const Eigen::Vector3d half = base_half_extents(m.inertia[0]);
  std::ofstream f(arm);
  for (int k = 0; k < kStrobeFrames; ++k) {
    const auto& r = run.rows[(run.rows.size() - 1) * static_cast<std::size_t>(k) / (kStrobeFrames - 1)];
    spatial::VecQ q(m.nq());
    for (int i = 0; i < 3; ++i) q[i] = r[cp + i];
    Eigen::Vector4d quat(r[cq], r[cq + 1], r[cq + 2], r[cq + 3]);
    q.segment<4>(3) = quat / quat.norm();
    for (int i = 0; i < n; ++i) q[7 + i] = r[cj + i];
    spatial::forward_kinematics(m, q, ws);
    const auto world = [&](int body, const Eigen::Vector3d& p) { return Eigen::Vector3d(ws.X_world[body].R * p + ws.X_world[body].p); };
    f << "# t = " << r[ct] << " s: arm segments\n";
    for (int i = 1; i <= n; ++i) put_segment(f, ws.X_world[m.parent[i]].p, ws.X_world[i].p);
    const Eigen::Vector3d ee_point = world(ee.body, ee.X_body.R * sc.ee_offset + ee.X_body.p);
    put_segment(f, ws.X_world[ee.body].p, ee_point);
    f << "\n\n# base box edges\n";
    const Eigen::Vector3d c = m.inertia[0].com;
    for (int a = 0; a < 3; ++a)  // the 12 edges: 4 along each body axis a
      for (int s1 : {-1, 1})
        for (int s2 : {-1, 1}) {
          Eigen::Vector3d lo, hi;
          const int b = (a + 1) % 3, cc = (a + 2) % 3;
          lo[a] = -half[a];
          hi[a] = half[a];
          lo[b] = hi[b] = s1 * half[b];
          lo[cc] = hi[cc] = s2 * half[cc];
          put_segment(f, world(0, c + lo), world(0, c + hi));
        }
    f << "\n\n# end-effector point\n";
    put_segment(f, ee_point, ee_point);
    f << "\n\n# target origin -> grasp point\n";
    put_segment(f, sc.target.position(r[ct]), sc.target.grasp(r[ct]).position);
    f << "\n\n";
  }
  f.close();
  if (!f) error = "cannot write " + arm.string();
  return static_cast<bool>(f);
}

bool render_spatial_run(const RunFiles& run0, const fs::path& dir, std::string& error) {
  const RunFiles run = with_derived_columns(run0);
  std::vector<Script> scripts;
  if (!run_scripts(script_run(run), scripts, error)) return false;  // first: a bad label writes nothing
  if (!make_dir(dir, error) || !write_data(run, dir / kRunData, error) || !write_spatial_arm(run, dir / kArmData, error)) return false;
  for (const Script& sc : scripts)
    if (!render(dir, sc, error)) return false;
  return true;
}

}  // namespace

bool render_run(const RunFiles& run, const std::string& out, std::string& error) {
  const fs::path dir(out);
  if (run.spatial()) return render_spatial_run(run, dir, error);
  std::vector<Script> scripts;
  if (!run_scripts(script_run(run), scripts, error)) return false;  // first: a bad label writes nothing
  if (!make_dir(dir, error) || !write_data(run, dir / kRunData, error)) return false;
  const int n = run.scenario.robot().links_size();

  // Stroboscopic view: the arm at regular instants, from the core's own kinematics.
  const Scenario sc = io::to_core(run.scenario);
  Workspace ws = make_workspace(sc.model);
  const fs::path arm = dir / kArmData;
  if (!replaceable(arm, error)) return false;
  {
    std::ofstream f(arm);
    const int frames = 12;
    const double r_box = std::max(0.1, sc.model.mount_base.norm());
    for (int k = 0; k < frames; ++k) {
      const auto& r = run.rows[(run.rows.size() - 1) * k / (frames - 1)];
      VecX pos(sc.model.nv()), vel = VecX::Zero(sc.model.nv());
      pos[0] = r[run.col("base_x")];
      pos[1] = r[run.col("base_y")];
      pos[2] = r[run.col("base_theta")];
      for (int i = 0; i < n; ++i) pos[3 + i] = r[run.col("q" + std::to_string(i + 1))];
      forward_kinematics(sc.model, ws, pos, vel);
      f << "# t = " << r[0] << "\n" << ws.com_world[0].x() << "," << ws.com_world[0].y() << "\n";
      for (int i = 1; i <= n + 1; ++i) f << ws.joint_world[i].x() << "," << ws.joint_world[i].y() << "\n";
      f << "\n\n";  // next gnuplot index: the base outline
      const double th = pos[2];
      for (int j = 0; j <= 4; ++j) {
        const double a = th + M_PI / 4 + j * M_PI / 2;
        f << pos[0] + r_box * std::sqrt(2.0) * std::cos(a) << "," << pos[1] + r_box * std::sqrt(2.0) * std::sin(a) << "\n";
      }
      f << "\n\n";
      f << r[run.col("target_x")] << "," << r[run.col("target_y")] << "\n\n\n";
    }
  }
  for (const Script& sc : scripts)
    if (!render(dir, sc, error)) return false;
  return true;
}

bool render_comparison(const std::vector<RunFiles>& runs, const std::string& out, std::string& error) {
  const fs::path dir(out);
  std::vector<ScriptRun> srs;
  std::vector<RunFiles> data;  // spatial runs: with the derived columns
  for (const auto& r : runs) data.push_back(r.spatial() ? with_derived_columns(r) : r);
  for (const auto& r : data) srs.push_back(script_run(r));
  Script script;
  if (!comparison_script(srs, script, error) || !make_dir(dir, error)) return false;
  for (std::size_t i = 0; i < data.size(); ++i)
    if (!write_data(data[i], dir / comparison_data(i), error)) return false;
  return render(dir, script, error);
}

namespace {

/// Figure f of a completed run; NaN when the run has none (not captured, no sensing).
double campaign_value(const v1::RunSummary& s, int f) {
  const double nan = std::nan("");
  switch (f) {
    case 0: return s.max_abs_reaction_torque();
    case 1: return s.base_attitude_drift();
    case 2: return s.captured() ? s.capture_time() : nan;
    case 3: {
      double m = 0;
      for (double d : s.max_abs_ddq()) m = std::max(m, d);
      return m;
    }
    case 4: return s.time_saturated();
    case 5: return s.captured() && s.measurements() > 0 ? s.estimation_position_error_at_capture() : nan;
    case 6: return s.has_grasp_peak_force() && s.has_contact_energy_lost() ? s.grasp_peak_force() : nan;  // a grasp made
    case 7: return s.has_grasp_peak_torque() && s.has_contact_energy_lost() ? s.grasp_peak_torque() : nan;
    case 8: {  // RIGID: the weld's impulse (COMPLIANT has none)
      if (!s.has_grasp_linear_impulse()) return nan;
      const auto& v = s.grasp_linear_impulse();
      return std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z());
    }
    case 9: return s.has_contact_energy_lost() ? s.contact_energy_lost() : nan;
    default: return nan;
  }
}

/// Log10 bins when every value is > 0 and they span more than 3 decades.
bool wants_log(const std::vector<double>& v) {
  if (v.empty()) return false;
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  return *lo > 0 && *hi / *lo > 1e3;
}

}  // namespace

bool render_campaign(const v1::Sweep& sweep, const std::vector<io::PointResult>& results,
                     const std::vector<std::string>& scatter, const std::string& out, std::string& error) {
  const fs::path dir(out);
  const int ns = io::sweep_solver_count(sweep);
  CampaignPlot plot;
  for (int j = 0; j < ns; ++j) plot.solvers.push_back(io::sweep_solver_label(sweep, j));
  for (const auto& p : sweep.parameters()) plot.parameters.push_back(p.field());
  std::vector<int> figures;
  for (const auto& name : scatter) {
    const int f = campaign_figure(name);
    if (f < 0) {
      error = "--y " + name + ": not a campaign figure (";
      for (int k = 0; k < kCampaignFigureCount; ++k) error += std::string(k ? ", " : "") + kCampaignFigures[k].name;
      error += ")";
      return false;
    }
    figures.push_back(f);
  }
  // The completed runs per solver, in point order.
  std::vector<std::vector<const io::PointResult*>> runs(static_cast<std::size_t>(ns));
  for (const auto& r : results)
    if (r.solver >= 0 && r.solver < ns && r.summary.outcome() == "COMPLETED") runs[static_cast<std::size_t>(r.solver)].push_back(&r);
  for (auto& v : runs)
    std::stable_sort(v.begin(), v.end(), [](const auto* a, const auto* b) { return a->index < b->index; });
  std::vector<std::vector<double>> all(kCampaignFigureCount);  // every solver's values: common bins
  for (const auto& v : runs)
    for (const auto* r : v)
      for (int f = 0; f < kCampaignFigureCount; ++f)
        if (const double x = campaign_value(r->summary, f); std::isfinite(x)) all[static_cast<std::size_t>(f)].push_back(x);
  for (int f = 0; f < kCampaignFigureCount; ++f) {
    plot.has_data.push_back(!all[static_cast<std::size_t>(f)].empty());
    plot.log_x.push_back(wants_log(all[static_cast<std::size_t>(f)]));
  }
  Script hist;
  std::vector<Script> scripts;
  if (!campaign_histogram_script(plot, hist, error)) return false;  // first: a bad label writes nothing
  scripts.push_back(hist);
  for (int f : figures) {
    Script sc;
    if (!campaign_scatter_script(plot, f, wants_log(all[static_cast<std::size_t>(f)]), sc, error)) return false;
    scripts.push_back(sc);
  }
  if (!make_dir(dir, error)) return false;
  for (int j = 0; j < ns; ++j) {
    const fs::path csv = dir / campaign_data(static_cast<std::size_t>(j));
    if (!replaceable(csv, error)) return false;
    std::ofstream f(csv);
    f << "index";
    for (const auto& p : plot.parameters) f << "," << p;
    f << ",captured";
    for (const auto& fig : kCampaignFigures) f << "," << fig.name;
    f << "\n";
    std::string line;
    for (const auto* r : runs[static_cast<std::size_t>(j)]) {
      line = std::to_string(r->index);
      for (double v : io::sweep_point(sweep, r->index)) {
        line += ',';
        io::append_double(line, v);
      }
      line += r->summary.captured() ? ",1" : ",0";
      for (int k = 0; k < kCampaignFigureCount; ++k) {
        const double x = campaign_value(r->summary, k);
        line += ',';
        if (std::isfinite(x)) io::append_double(line, x);
        else line += "NaN";
      }
      f << line << "\n";
    }
    f.close();
    if (!f) {
      error = "cannot write " + csv.string();
      return false;
    }
  }
  // Histograms: 20 common bins per figure (log10-spaced when plot.log_x), one gnuplot index each.
  const fs::path hcsv = dir / kCampaignHistData;
  if (!replaceable(hcsv, error)) return false;
  {
    constexpr int kBins = 20;
    std::ofstream f(hcsv);
    for (int k = 0; k < kCampaignFigureCount; ++k) {
      f << "# " << kCampaignFigures[k].name << ": lo,hi,runs per solver\n";
      const auto& v = all[static_cast<std::size_t>(k)];
      if (v.empty()) {
        f << "0,1";  // an index gnuplot can skip (the script does not draw it)
        for (int j = 0; j < ns; ++j) f << ",0";
        f << "\n\n\n";
        continue;
      }
      const bool lg = plot.log_x[static_cast<std::size_t>(k)];
      const auto [mn, mx] = std::minmax_element(v.begin(), v.end());
      double lo = lg ? std::log10(*mn) : *mn, hi = lg ? std::log10(*mx) : *mx;
      if (!(hi > lo)) {  // all equal: one bin around the value
        const double pad = std::max(std::abs(lo) * 0.05, 1e-12);
        lo -= pad;
        hi += pad;
      }
      const double w = (hi - lo) / kBins;
      std::vector<std::vector<long>> count(static_cast<std::size_t>(ns), std::vector<long>(kBins, 0));
      for (int j = 0; j < ns; ++j)
        for (const auto* r : runs[static_cast<std::size_t>(j)]) {
          const double x = campaign_value(r->summary, k);
          if (!std::isfinite(x)) continue;
          const double t = lg ? std::log10(x) : x;
          const int b = std::clamp(static_cast<int>(std::floor((t - lo) / w)), 0, kBins - 1);
          ++count[static_cast<std::size_t>(j)][static_cast<std::size_t>(b)];
        }
      std::string line;
      for (int b = 0; b < kBins; ++b) {
        const double e0 = lo + w * b, e1 = b + 1 == kBins ? hi : lo + w * (b + 1);
        line.clear();
        io::append_double(line, lg ? std::pow(10.0, e0) : e0);
        line += ',';
        io::append_double(line, lg ? std::pow(10.0, e1) : e1);
        for (int j = 0; j < ns; ++j) line += "," + std::to_string(count[static_cast<std::size_t>(j)][static_cast<std::size_t>(b)]);
        f << line << "\n";
      }
      f << "\n\n";
    }
    f.close();
    if (!f) {
      error = "cannot write " + hcsv.string();
      return false;
    }
  }
  for (const Script& sc : scripts)
    if (!render(dir, sc, error)) return false;
  return true;
}

bool render_script(const std::string& dir, const Script& script, std::string& error) { return render(fs::path(dir), script, error); }

bool write_plot_file(const std::string& file, const std::string& text, std::string& error) {
  if (!replaceable(file, error)) return false;
  std::ofstream f(file, std::ios::binary);
  f << text;
  f.close();
  if (!f) error = "cannot write " + file;
  return static_cast<bool>(f);
}

bool gnuplot_available() {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return false;
  std::string p = path;
  std::size_t pos = 0;
  while (pos <= p.size()) {
    const std::size_t colon = p.find(':', pos);
    const std::string d = p.substr(pos, colon == std::string::npos ? std::string::npos : colon - pos);
    const fs::path g = fs::path(d.empty() ? "." : d) / "gnuplot";
    if (::access(g.c_str(), X_OK) == 0 && !fs::is_directory(g)) return true;
    if (colon == std::string::npos) break;
    pos = colon + 1;
  }
  return false;
}

}  // namespace capture::plot
