// Admission: validation, budgets, idempotency, the store insert (server/admission.h).
#include "server/admission.h"

#include <cstdio>
#include <random>
#include <tuple>

#include "scenario/scenario_io.h"
#include "server/log.h"

namespace capture::server {

namespace {
/// The robot of a validated scenario: ("planar", links) or ("urdf", moving joints).
std::pair<std::string, int> robot_of(const v1::Scenario& sc) {
  if (io::is_spatial(sc)) return {"urdf", sc.initial_state().q_size()};
  return {"planar", sc.robot().links_size()};
}
}  // namespace

std::string mib_text(double bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f", bytes / (1024.0 * 1024.0));
  return b;
}

Admission::Admission(Store& store, WorkSource& source, FanOut& fan, const ManagerOptions& opt,
                     const std::atomic<bool>& draining)
    : store_(store), source_(source), fan_(fan), opt_(opt), draining_(draining),
      id_state_(std::random_device{}() ^ (static_cast<std::uint64_t>(now_ns()) << 1)) {}

std::string Admission::new_id() {
  std::lock_guard lk(id_mu_);
  // splitmix64: unique, unguessable enough for names (not a secret).
  std::uint64_t z = (id_state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  z ^= z >> 31;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(z));
  return buf;
}

RunRecord Admission::new_record(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                                const std::string& owner) {
  RunRecord r;
  r.id = new_id();
  r.request_id = request_id;
  r.state = RunStateCode::kQueued;
  r.scenario = bytes;
  r.scenario_name = sc.name();
  r.create_time_ns = now_ns();
  r.owner = owner;
  std::tie(r.robot_kind, r.joint_count) = robot_of(sc);
  return r;
}

std::optional<grpc::Status> Admission::refuse_request(const std::string& request_id) const {
  if (draining_)
    return grpc::Status{grpc::StatusCode::UNAVAILABLE, "the server is draining; retry on another instance or later"};
  if (request_id.size() > 128)
    return grpc::Status{grpc::StatusCode::INVALID_ARGUMENT, "request_id: must be at most 128 characters"};
  // PostgreSQL's text refuses NUL (SQLSTATE 22021): refused here on both backends, never a retryable UNAVAILABLE.
  if (request_id.find('\0') != std::string::npos)
    return grpc::Status{grpc::StatusCode::INVALID_ARGUMENT, "request_id: must not contain a NUL character"};
  return std::nullopt;
}

std::string Admission::over_run_bytes(double est_bytes) const {
  if (est_bytes <= opt_.max_run_bytes) return "";
  return "scenario.sim.output_rate: the trajectory would take up to " + mib_text(est_bytes) +
         " MiB, over this server's limit of " + mib_text(opt_.max_run_bytes) +
         " MiB per run (--max-run-mib): lower sim.duration or sim.output_rate";
}

std::optional<grpc::Status> Admission::refuse_disk(double free_bytes, double est_bytes, double reserved_bytes,
                                                   const std::string& what, const std::string& not_stored) const {
  if (opt_.min_free_bytes < 0 || free_bytes < 0 || free_bytes >= est_bytes + reserved_bytes + opt_.min_free_bytes)
    return std::nullopt;
  return grpc::Status{grpc::StatusCode::RESOURCE_EXHAUSTED,
                      "the data dir has " + mib_text(free_bytes) + " MiB free: " + what + " may store up to " +
                          mib_text(est_bytes) + " MiB, the runs queued and running " + mib_text(reserved_bytes) +
                          " MiB, and " + mib_text(opt_.min_free_bytes) + " MiB are kept free (--min-free-mib): " +
                          not_stored + "; retry later"};
}

grpc::Status Admission::not_stored(const std::string& what, int code, const std::string& err) {
  // Nothing was stored; the server goes on serving reads and recovers when the disk does.
  if (code == kStoreFull)
    return {grpc::StatusCode::RESOURCE_EXHAUSTED, "the data dir is full: the " + what + " was not stored (" + err + ")"};
  if (code == kStoreInvalidData)  // PostgreSQL refuses a value (class 22): retrying cannot help
    return {grpc::StatusCode::INVALID_ARGUMENT,
            "the run store refuses a value of the " + what + " (a NUL character in a name?): not stored"};
  if (code == kStoreReadOnly || code == kStoreIoErr || code == kStoreCantOpen)
    return {grpc::StatusCode::UNAVAILABLE, "the data dir cannot be written: the " + what + " was not stored (" + err + ")"};
  return {grpc::StatusCode::UNAVAILABLE, "cannot store the " + what + ": " + err};
}

grpc::Status Admission::validate(const v1::Scenario& sc, v1::ValidateScenarioResponse* out) const {
  std::vector<io::FieldError> warnings;
  const auto errors = io::validate(sc, warnings);
  out->set_valid(errors.empty());
  for (const auto& e : errors) {
    auto* v = out->add_violations();
    v->set_field(e.field);
    v->set_description(e.rule);
  }
  for (const auto& w : warnings) {
    auto* v = out->add_warnings();
    v->set_field(w.field);
    v->set_description(w.rule);
  }
  return grpc::Status::OK;
}

grpc::Status Admission::submit(const v1::Scenario& sc, const std::string& request_id, const std::string& owner,
                               Admitted& out) {
  if (auto refused = refuse_request(request_id)) return *refused;
  const auto errors = io::validate(sc);
  if (!errors.empty()) {
    std::string msg = "scenario is invalid: ";
    for (std::size_t i = 0; i < errors.size(); ++i) msg += (i ? "; " : "") + ("scenario." + errors[i].to_string());
    return {grpc::StatusCode::INVALID_ARGUMENT, msg};
  }
  const double est_bytes = io::estimated_run_bytes(sc);
  if (const std::string over = over_run_bytes(est_bytes); !over.empty())
    return {grpc::StatusCode::INVALID_ARGUMENT, "scenario is invalid: " + over};
  std::string bytes;
  sc.SerializeToString(&bytes);
  // Idempotency keys are the submitter's own: (owner, request_id).
  if (!request_id.empty())
    if (auto r = store_.find_by_request_id(owner, request_id)) return earlier(*r, bytes, out);
  if (opt_.shared_store) return submit_shared(sc, bytes, request_id, owner, est_bytes, out);
  return submit_local(sc, bytes, request_id, owner, est_bytes, out);
}

grpc::Status Admission::earlier(const RunRecord& r, const std::string& bytes, Admitted& out) {
  out.run = r;
  out.earlier = true;
  out.same = r.scenario == bytes;
  return grpc::Status::OK;
}

grpc::Status Admission::submit_local(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                                     const std::string& owner, double est_bytes, Admitted& out) {
  const double free_bytes = store_.free_bytes();
  auto refuse = [&](const Backlog& b) -> std::optional<grpc::Status> {
    if (b.stopping) return grpc::Status{grpc::StatusCode::UNAVAILABLE, "the server is draining"};
    if (auto no = refuse_disk(free_bytes, est_bytes, b.reserved_bytes, "this run", "the run was not stored")) return no;
    if (b.queued >= opt_.max_queue)
      return grpc::Status{grpc::StatusCode::RESOURCE_EXHAUSTED,
                          "the run queue is full (" + std::to_string(opt_.max_queue) + " queued); retry later"};
    return std::nullopt;
  };
  if (auto refused = source_.hold(1, refuse)) return *refused;
  out.run = new_record(sc, bytes, request_id, owner);
  std::string err;
  int code = 0;
  const bool stored = store_.insert(out.run, err, code);  // group commit with concurrent submissions
  if (!stored) {
    source_.release(1, {});
    if (!request_id.empty())
      if (auto existing = store_.find_by_request_id(owner, request_id)) return earlier(*existing, bytes, out);
    return not_stored("run", code, err);
  }
  fan_.publish(stored_update(out.run));  // QUEUED before a worker can publish RUNNING
  source_.release(1, {make_active(out.run, sc, est_bytes)});
  return grpc::Status::OK;
}

grpc::Status Admission::submit_shared(const v1::Scenario& sc, const std::string& bytes, const std::string& request_id,
                                      const std::string& owner, double est_bytes, Admitted& out) {
  // The bound is on the runs QUEUED in the shared store; the disk budget is the
  // database's (free_bytes: unknown).
  auto refuse = [&](const Backlog& b) -> std::optional<grpc::Status> {
    if (b.queued < opt_.max_queue) return std::nullopt;
    return grpc::Status{grpc::StatusCode::RESOURCE_EXHAUSTED, "the run queue is full (" + std::to_string(opt_.max_queue) +
                                                                  " queued across the replicas); retry later"};
  };
  if (auto refused = source_.hold(1, refuse)) return *refused;
  RunRecord r = new_record(sc, bytes, request_id, owner);
  std::string err;
  int code = 0;
  bool existed = false;
  // The database's unique index on (owner, request_id) decides, whichever replica got the other copy.
  const bool stored = request_id.empty() ? store_.insert(r, err, code) : store_.insert_or_get(r, existed, err, code);
  if (!stored || existed) source_.release(1, {});
  if (!stored) {
    // The store's detail (database host, user) goes to the log with the run id, never to a client.
    warn(r.id, "submission not stored (store code " + std::to_string(code) + "): " + err);
    if (code == kStoreUnavailable)
      return {grpc::StatusCode::UNAVAILABLE, "the run store is unavailable: the run was not stored; retry"};
    if (code == kStoreFull) return {grpc::StatusCode::RESOURCE_EXHAUSTED, "the run store is full: the run was not stored"};
    if (code == kStoreInvalidData)
      return {grpc::StatusCode::INVALID_ARGUMENT,
              "the run store refuses a value of the submission (a NUL character in scenario.name?): not stored"};
    return {grpc::StatusCode::UNAVAILABLE, "the run store failed: the run was not stored; retry"};
  }
  if (existed) return earlier(r, bytes, out);
  // QUEUED before a worker here can publish RUNNING (another replica's worker may still come first:
  // each replica's writer is its own, docs/replicas.md).
  fan_.publish(stored_update(r));
  source_.release(1, {make_active(r, sc, est_bytes)});  // counted, and a worker woken
  out.run = std::move(r);
  return grpc::Status::OK;
}

void Admission::queued(const RunRecord& r, std::chrono::steady_clock::time_point t_enter) {
  info(r.id, "QUEUED (" + r.scenario_name + (r.request_id.empty() ? "" : ", request_id " + r.request_id) +
                 (opt_.shared_store ? ", replica " + opt_.replica_id : std::string()) + ")");
  latency_.record(std::chrono::duration<double>(std::chrono::steady_clock::now() - t_enter).count());
}

void Admission::log_budget() const {
  const double free_bytes = store_.free_bytes();
  info("", "disk budget: data dir " + (free_bytes >= 0 ? mib_text(free_bytes) + " MiB free" : std::string("free space unknown")) +
               "; a run may store up to " + mib_text(opt_.max_run_bytes) + " MiB (--max-run-mib); " +
               (opt_.min_free_bytes < 0 ? std::string("no free-space check (--min-free-mib -1)")
                                        : "submissions are refused unless the free space covers their estimate, the queued "
                                          "and running runs' and " + mib_text(opt_.min_free_bytes) + " MiB (--min-free-mib)"));
}

void Admission::log_latency() const {
  if (latency_.count() == 0) return;
  char line[200];
  std::snprintf(line, sizeof line, "submissions stored: %llu, time inside the server p50 %.3f ms, p99 %.3f ms, max %.3f ms",
                static_cast<unsigned long long>(latency_.count()), latency_.quantile(0.5) * 1e3,
                latency_.quantile(0.99) * 1e3, latency_.max() * 1e3);
  info("", line);
}

}  // namespace capture::server
