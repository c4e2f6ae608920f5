// A run held in memory: its entry made from its stored record (server/active_run.h).
#include "server/active_run.h"

#include <algorithm>
#include <cmath>

#include "scenario/scenario_io.h"

namespace capture::server {

double sample_period(const v1::Scenario& sc) {
  const double dt = sc.sim().has_dt() ? sc.sim().dt() : 1e-3;
  if (!io::is_spatial(sc)) return dt;
  const double rate = sc.sim().has_output_rate() ? sc.sim().output_rate() : io::default_output_rate(dt);
  return dt * (rate > 0 ? std::max(1.0, std::round(1.0 / (rate * dt))) : 1.0);
}

std::shared_ptr<ActiveRun> make_active(const RunRecord& r, const v1::Scenario& sc, double est_bytes) {
  auto a = std::make_shared<ActiveRun>();
  a->id = r.id;
  a->sweep_id = r.sweep_id;
  a->sweep_point = r.sweep_point;
  a->sweep_solver = r.sweep_solver;
  a->duration = sc.sim().duration();
  a->dt = sample_period(sc);
  a->est_bytes = est_bytes;
  return a;
}

std::shared_ptr<ActiveRun> make_active(const RunRecord& r) {
  v1::Scenario sc;
  sc.ParseFromString(r.scenario);
  return make_active(r, sc, io::estimated_run_bytes(sc));
}

}  // namespace capture::server
