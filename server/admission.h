// Admission: what a submission must pass before it is stored QUEUED.
// Validation (the scenario rules, the trajectory bound --max-run-mib),
// budgets (the queue bound --max-queue and the disk budget --min-free-mib,
// both held in the source of work), idempotency ((owner, request_id) is the
// key), and the store insert. The sweeps' admission (server/sweeps/) uses
// the same rules for every sample.
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

#include "capture/v1/service.pb.h"
#include "server/fanout/fan_out.h"
#include "server/latency.h"
#include "server/manager_options.h"
#include "server/store.h"
#include "server/work/work_source.h"

namespace capture::server {

/// What admission made of a submission it did not refuse.
struct Admitted {
  RunRecord run;         ///< the run stored QUEUED now, or the earlier one of the same (owner, request_id)
  bool earlier = false;  ///< the key was taken: `run` is the earlier submission's
  bool same = true;      ///< (earlier) of the same scenario: it answers for this one
};

class Admission {
 public:
  /// `draining`: set once the server drains; every submission is refused from then on.
  Admission(Store& store, WorkSource& source, FanOut& fan, const ManagerOptions& opt,
            const std::atomic<bool>& draining);

  /// SubmitScenario: the run stored QUEUED and handed to the source of work,
  /// or the submitter's earlier run of the same request_id (`out`), or a refusal.
  grpc::Status submit(const v1::Scenario& sc, const std::string& request_id, const std::string& owner, Admitted& out);
  /// A run admission stored, once it is answered: logged, and its time inside
  /// the server (from `t_enter`) recorded (submit published it QUEUED before
  /// a worker could start it).
  void queued(const RunRecord& r, std::chrono::steady_clock::time_point t_enter);
  /// ValidateScenario: every violation of the scenario rules.
  grpc::Status validate(const v1::Scenario& sc, v1::ValidateScenarioResponse* out) const;

  // What the sweeps' admission shares.
  /// A fresh id for a run or a sweep.
  std::string new_id();
  /// A new QUEUED run of `sc` (serialized: `bytes`), not yet stored.
  RunRecord new_record(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                       const std::string& owner);
  /// What every submission is refused for first: the server draining, a
  /// request_id over 128 characters or holding a NUL.
  std::optional<grpc::Status> refuse_request(const std::string& request_id) const;
  /// Why a run whose trajectory may take `est_bytes` is over --max-run-mib ("" if it is not).
  std::string over_run_bytes(double est_bytes) const;
  /// The disk budget: a refusal unless the data dir's `free_bytes` (< 0:
  /// unknown) cover `est_bytes` (what `what` may store), the runs held's
  /// `reserved_bytes` and --min-free-mib; `not_stored` says what was not stored.
  std::optional<grpc::Status> refuse_disk(double free_bytes, double est_bytes, double reserved_bytes,
                                          const std::string& what, const std::string& not_stored) const;
  /// A failed insert of a `what` ("run", "sweep") into the server's own store as the submitter's status.
  static grpc::Status not_stored(const std::string& what, int code, const std::string& err);

  const LatencyHistogram& latency() const { return latency_; }
  /// At start: the disk budget as it stands.
  void log_budget() const;
  /// At drain: the submissions' time inside the server.
  void log_latency() const;

 private:
  /// The rest of submit: one server owning its store, or a replica of a shared one.
  grpc::Status submit_local(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                            const std::string& owner, double est_bytes, Admitted& out);
  grpc::Status submit_shared(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                             const std::string& owner, double est_bytes, Admitted& out);
  /// The stored run `r` of an earlier submission with the same key answers
  /// for this one, of scenario `bytes`, if it is of the same.
  static grpc::Status earlier(const RunRecord& r, const std::string& bytes, Admitted& out);

  Store& store_;
  WorkSource& source_;
  FanOut& fan_;
  const ManagerOptions opt_;
  const std::atomic<bool>& draining_;
  std::mutex id_mu_;
  std::uint64_t id_state_;
  LatencyHistogram latency_;  ///< accepted submissions, entry to reply; logged at drain
};

/// "12.3": `bytes` in MiB, as the budgets' messages give them.
std::string mib_text(double bytes);

}  // namespace capture::server
