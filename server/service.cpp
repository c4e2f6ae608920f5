#include "server/service.h"

#include "scenario/scenario_io.h"
#include "server/log.h"
#include "server/stored_text.h"
#include "text/utf8.h"

namespace capture::server {
namespace {
/// Unknown fields (a binary request keeps them) and unknown enum numbers
/// anywhere in a request: INVALID_ARGUMENT naming each by its path.
/// `skip`: the scenario, which validation checks and reports with the rest.
grpc::Status check_request(const google::protobuf::Message& req, const char* skip = nullptr) {
  std::vector<io::FieldError> errors;
  io::check_wire(req, errors, "", skip ? req.GetDescriptor()->FindFieldByName(skip) : nullptr);
  if (errors.empty()) return grpc::Status::OK;
  std::string msg = "invalid request: ";
  for (std::size_t i = 0; i < errors.size(); ++i) msg += (i ? "; " : "") + errors[i].to_string();
  return {grpc::StatusCode::INVALID_ARGUMENT, msg};
}
/// The result of a run that ended without ever running (cancelled while
/// queued, or failed before its first step): the trajectory.csv header its
/// engine would have written, and a summary of the stored record.
void unstarted_result(const RunRecord& r, std::string& csv_header, v1::RunSummary& s) {
  v1::Scenario sc;
  const bool parsed = sc.ParseFromString(r.scenario);
  const bool spatial = r.robot_kind == "urdf" || (parsed && io::is_spatial(sc));
  if (r.joint_count > 0)
    csv_header = (spatial ? io::spatial_csv_header(r.joint_count, parsed && io::spatial_pose_columns(sc),
                                                   parsed && io::spatial_grasp_columns(sc),
                                                   parsed ? io::spatial_wheel_columns(sc) : 0)
                          : io::csv_header(r.joint_count)) + "\n";
  s.set_outcome(r.state == RunStateCode::kCancelled ? "CANCELLED" : "FAILED");
  s.set_failure(r.failure);
  s.set_final_time(0.0);
  s.set_trajectory_format(spatial ? "spatial/1" : "planar/1");
}

/// Status messages at most this many bytes: a message travels in a trailer
/// (HTTP/2 metadata, whose limit a client enforces), so a long one would turn
/// a clear refusal into a transport error.
constexpr std::size_t kMaxStatusBytes = 2048;

/// A status as a client receives it: valid UTF-8, at most kMaxStatusBytes,
/// cut on a character boundary and saying so.
grpc::Status bounded(const grpc::Status& st) {
  const std::string& m = st.error_message();
  if (m.size() <= kMaxStatusBytes && text::invalid_utf8_at(m) == std::string::npos) return st;
  return {st.error_code(), text::truncate_utf8(text::repair_utf8(m), kMaxStatusBytes, " ... (message cut at 2 KiB)"),
          st.error_details()};
}

/// Runs one handler: no exception escapes it (gRPC would answer UNKNOWN and
/// say nothing): one that does is logged and answered INTERNAL naming the
/// call and what it concerned. Every status is bounded().
template <class Body>
grpc::Status guarded(const char* call, const std::string& subject, Body&& body) {
  std::string why;
  try {
    return bounded(body());
  } catch (const std::exception& e) {
    why = e.what();
  } catch (...) {
    why = "an exception that is not a std::exception";
  }
  const std::string run_id = subject.rfind("runs/", 0) == 0 ? subject.substr(5) : std::string();
  error(run_id, std::string(call) + " of " + subject + " failed inside the server: " + why);
  return bounded({grpc::StatusCode::INTERNAL,
                  std::string(call) + " of " + subject + " failed inside the server (" + why + "); the server logged it"});
}
#define CAPTURE_ALLOW(ctx, role, action)                                \
  Identity who;                                                         \
  if (grpc::Status st_ = allow(ctx, role, action, who); !st_.ok()) return st_

}  // namespace

grpc::Status CaptureServiceImpl::allow(grpc::ServerContext* ctx, Role min, const char* action, Identity& who) const {
  if (grpc::Status st = auth_.authenticate(ctx, who); !st.ok()) return st;
  return require(who, min, action);
}

grpc::Status CaptureServiceImpl::SubmitScenario(grpc::ServerContext* ctx, const v1::SubmitScenarioRequest* req, v1::Run* out) {
  return guarded("SubmitScenario", req->request_id().empty() ? std::string("a new run") : "request_id " + req->request_id(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kOperator, "SubmitScenario");
    if (grpc::Status st_ = check_request(*req, "scenario"); !st_.ok()) return st_;
    if (!req->has_scenario()) return {grpc::StatusCode::INVALID_ARGUMENT, "scenario: is required"};
    return m_.submit(req->scenario(), req->request_id(), who.name, out);
  });
}

grpc::Status CaptureServiceImpl::ValidateScenario(grpc::ServerContext* ctx, const v1::ValidateScenarioRequest* req,
                                                  v1::ValidateScenarioResponse* out) {
  return guarded("ValidateScenario", std::string("a scenario"), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kViewer, "ValidateScenario");
    if (grpc::Status st_ = check_request(*req, "scenario"); !st_.ok()) return st_;
    return m_.validate(req->scenario(), out);
  });
}

grpc::Status CaptureServiceImpl::GetRun(grpc::ServerContext* ctx, const v1::GetRunRequest* req, v1::Run* out) {
  return guarded("GetRun", req->name(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kViewer, "GetRun");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    return m_.get(req->name(), out);
  });
}

grpc::Status CaptureServiceImpl::ListRuns(grpc::ServerContext* ctx, const v1::ListRunsRequest* req, v1::ListRunsResponse* out) {
  return guarded("ListRuns", std::string("the runs"), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kViewer, "ListRuns");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    return m_.list(*req, out);
  });
}

grpc::Status CaptureServiceImpl::CancelRun(grpc::ServerContext* ctx, const v1::CancelRunRequest* req, v1::Run* out) {
  return guarded("CancelRun", req->name(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kOperator, "CancelRun");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    if (who.role != Role::kAdmin) {
      std::string owner;
      if (grpc::Status st = m_.owner(req->name(), owner); !st.ok()) return st;
      if (owner != who.name)
        return {grpc::StatusCode::PERMISSION_DENIED,
                "CancelRun of another's run needs the admin role; " + req->name() + " belongs to " + owner};
    }
    return m_.cancel(req->name(), out);
  });
}

v1::StreamStats CaptureServiceImpl::stats(long dropped_samples, long dropped_updates) const {
  v1::StreamStats s;
  s.set_dropped_samples(dropped_samples);
  s.set_dropped_updates(dropped_updates);
  s.set_streams_open(streams_.open());
  s.set_streams_rejected(streams_.rejected());
  return s;
}

grpc::Status CaptureServiceImpl::WatchRun(grpc::ServerContext* ctx, const v1::WatchRunRequest* req,
                                          grpc::ServerWriter<v1::WatchRunResponse>* writer) {
  return guarded("WatchRun", req->name(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kViewer, "WatchRun");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    StreamLimiter::Slot slot;
    if (grpc::Status st = streams_.acquire(who.name, slot); !st.ok()) return st;
    std::shared_ptr<Watcher> w;
    std::optional<v1::RunUpdate> final_update;
    grpc::Status st = m_.watch(req->name(), req->max_rate(), w, final_update);
    if (!st.ok()) return st;
    if (final_update) {
      v1::WatchRunResponse r;
      *r.mutable_update() = *final_update;
      *r.mutable_stats() = stats(0, 0);
      writer->Write(r);
      return grpc::Status::OK;
    }
    v1::WatchRunResponse msg;
    auto shed = [&] {
      if (w->dropped_samples() + w->dropped_updates() > 0)
        info(req->name().substr(5), "WatchRun of " + who.name + " ended, slow reader: shed " +
                                                             std::to_string(w->dropped_samples()) + " samples, " +
                                                             std::to_string(w->dropped_updates()) + " updates");
    };
    for (;;) {
      if (ctx->IsCancelled()) break;  // client left or deadline passed
      if (!w->pop(msg, std::chrono::milliseconds(200))) {
        if (m_.draining()) break;
        continue;
      }
      const bool last = msg.has_update() && is_terminal(msg.update().state());
      if (last) *msg.mutable_stats() = stats(w->dropped_samples(), w->dropped_updates());
      if (!writer->Write(msg)) break;
      if (last) {
        m_.unwatch(req->name(), w);
        shed();
        return grpc::Status::OK;
      }
    }
    m_.unwatch(req->name(), w);
    shed();
    if (ctx->IsCancelled()) return {grpc::StatusCode::CANCELLED, "watch cancelled"};
    return {grpc::StatusCode::UNAVAILABLE, "the server is draining; watch again after it restarts"};
  });
}

grpc::Status CaptureServiceImpl::GetRunResult(grpc::ServerContext* ctx, const v1::GetRunResultRequest* req,
                                              grpc::ServerWriter<v1::GetRunResultResponse>* writer) {
  return guarded("GetRunResult", req->name(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kViewer, "GetRunResult");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    StreamLimiter::Slot slot;
    if (grpc::Status st = streams_.acquire(who.name, slot); !st.ok()) return st;
    RunRecord rec;
    grpc::Status st = m_.finished_record(req->name(), rec);
    if (!st.ok()) return st;
    v1::GetRunResultResponse msg;
    bool ok = true;
    if (rec.summary.empty()) {
      // Ended before its first step: the header and a summary of the record,
      // so every ended run's result has the same shape.
      std::string header;
      unstarted_result(rec, header, *msg.mutable_summary());
      if (!header.empty()) {
        v1::GetRunResultResponse head;
        head.set_csv(header);
        if (!writer->Write(head)) return {grpc::StatusCode::CANCELLED, "result stream cancelled"};
      }
      *msg.mutable_stats() = stats(0, 0);
      writer->Write(msg);
      return grpc::Status::OK;
    }
    // Pieces of whole rows, at most 64 KiB: a reader that stalls pins one stored
    // chunk and one piece (gRPC's Write blocks once its flow-control window is
    // full), and no store lock is held across a Write.
    constexpr std::size_t kPieceBytes = 64 << 10;
    m_.store().read_chunks(rec.id, [&](const std::string& csv) {
      for (std::size_t off = 0; off < csv.size();) {
        if (ctx->IsCancelled()) return ok = false;
        std::size_t end = std::min(csv.size(), off + kPieceBytes);
        if (end < csv.size())
          if (const std::size_t nl = csv.rfind('\n', end - 1); nl != std::string::npos && nl >= off) end = nl + 1;
        msg.set_csv(csv.data() + off, end - off);
        if (!(ok = writer->Write(msg))) return false;
        off = end;
      }
      return true;
    });
    if (!ok) return {grpc::StatusCode::CANCELLED, "result stream cancelled"};
    // A chunk not read (the store went away mid-way): never a result cut short under OK.
    if (const int code = m_.store().last_code(); code != kStoreOk) {
      warn(rec.id, "GetRunResult cut short: a trajectory chunk could not be read (" + m_.store().last_error() + ")");
      return {grpc::StatusCode::UNAVAILABLE, req->name() + ": the result could not be read to its end (the run store " +
                                                 (code == kStoreUnavailable ? "is unavailable" : "failed") +
                                                 "); fetch it again"};
    }
    msg.Clear();
    if (!read_summary(rec.summary, *msg.mutable_summary())) msg.clear_summary();
    *msg.mutable_stats() = stats(0, 0);
    writer->Write(msg);
    return grpc::Status::OK;
  });
}

// ---------------------------------------------------------------- sweeps

grpc::Status CaptureServiceImpl::SubmitSweep(grpc::ServerContext* ctx, const v1::SubmitSweepRequest* req, v1::SweepRun* out) {
  return guarded("SubmitSweep", req->request_id().empty() ? std::string("a new sweep") : "request_id " + req->request_id(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kOperator, "SubmitSweep");
    if (grpc::Status st_ = check_request(*req, "sweep"); !st_.ok()) return st_;
    if (!req->has_sweep()) return {grpc::StatusCode::INVALID_ARGUMENT, "sweep: is required"};
    return m_.submit_sweep(req->sweep(), req->request_id(), who.name, out);
  });
}

grpc::Status CaptureServiceImpl::GetSweep(grpc::ServerContext* ctx, const v1::GetSweepRequest* req, v1::SweepRun* out) {
  return guarded("GetSweep", req->name(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kViewer, "GetSweep");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    return m_.get_sweep(req->name(), out);
  });
}

grpc::Status CaptureServiceImpl::ListSweeps(grpc::ServerContext* ctx, const v1::ListSweepsRequest* req,
                                            v1::ListSweepsResponse* out) {
  return guarded("ListSweeps", std::string("the sweeps"), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kViewer, "ListSweeps");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    return m_.list_sweeps(*req, out);
  });
}

grpc::Status CaptureServiceImpl::CancelSweep(grpc::ServerContext* ctx, const v1::CancelSweepRequest* req, v1::SweepRun* out) {
  return guarded("CancelSweep", req->name(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kOperator, "CancelSweep");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    if (who.role != Role::kAdmin) {
      std::string owner;
      if (grpc::Status st = m_.sweep_owner(req->name(), owner); !st.ok()) return st;
      if (owner != who.name)
        return {grpc::StatusCode::PERMISSION_DENIED,
                "CancelSweep of another's sweep needs the admin role; " + req->name() + " belongs to " + owner};
    }
    return m_.cancel_sweep(req->name(), out);
  });
}

grpc::Status CaptureServiceImpl::WatchSweep(grpc::ServerContext* ctx, const v1::WatchSweepRequest* req,
                                            grpc::ServerWriter<v1::WatchSweepResponse>* writer) {
  return guarded("WatchSweep", req->name(), [&]() -> grpc::Status {
    CAPTURE_ALLOW(ctx, Role::kViewer, "WatchSweep");
    if (grpc::Status st_ = check_request(*req); !st_.ok()) return st_;
    StreamLimiter::Slot slot;
    if (grpc::Status st = streams_.acquire(who.name, slot); !st.ok()) return st;
    std::shared_ptr<LiveSweep> live;
    std::optional<v1::SweepRun> final_sweep;
    if (grpc::Status st = m_.watch_sweep(req->name(), live, final_sweep); !st.ok()) return st;
    v1::WatchSweepResponse msg;
    if (final_sweep) {
      *msg.mutable_sweep() = *final_sweep;
      writer->Write(msg);
      return grpc::Status::OK;
    }
    // Each message says where the sweep stands now: a slow reader skips to the
    // latest (nothing queues up), and the last one is the ended sweep.
    long seen = -1;
    for (;;) {
      if (ctx->IsCancelled()) return {grpc::StatusCode::CANCELLED, "watch cancelled"};
      if (!m_.next_sweep_update(live, seen, msg, std::chrono::milliseconds(200))) {
        if (m_.draining()) return {grpc::StatusCode::UNAVAILABLE, "the server is draining; watch again after it restarts"};
        continue;
      }
      if (!writer->Write(msg)) return {grpc::StatusCode::CANCELLED, "watch cancelled"};
      if (is_terminal(msg.sweep().state())) return grpc::Status::OK;
    }
  });
}

}  // namespace capture::server
