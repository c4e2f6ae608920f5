#include "server/service.h"

namespace capture::server {
namespace {
bool terminal(v1::Run::State s) { return s == v1::Run::DONE || s == v1::Run::FAILED || s == v1::Run::CANCELLED; }
}  // namespace

grpc::Status CaptureServiceImpl::SubmitScenario(grpc::ServerContext*, const v1::SubmitScenarioRequest* req, v1::Run* out) {
  if (!req->has_scenario()) return {grpc::StatusCode::INVALID_ARGUMENT, "scenario: is required"};
  return m_.submit(req->scenario(), req->request_id(), out);
}

grpc::Status CaptureServiceImpl::ValidateScenario(grpc::ServerContext*, const v1::ValidateScenarioRequest* req,
                                                  v1::ValidateScenarioResponse* out) {
  return m_.validate(req->scenario(), out);
}

grpc::Status CaptureServiceImpl::GetRun(grpc::ServerContext*, const v1::GetRunRequest* req, v1::Run* out) {
  return m_.get(req->name(), out);
}

grpc::Status CaptureServiceImpl::ListRuns(grpc::ServerContext*, const v1::ListRunsRequest* req, v1::ListRunsResponse* out) {
  return m_.list(*req, out);
}

grpc::Status CaptureServiceImpl::CancelRun(grpc::ServerContext*, const v1::CancelRunRequest* req, v1::Run* out) {
  return m_.cancel(req->name(), out);
}

grpc::Status CaptureServiceImpl::WatchRun(grpc::ServerContext* ctx, const v1::WatchRunRequest* req,
                                          grpc::ServerWriter<v1::WatchRunResponse>* writer) {
  std::shared_ptr<Watcher> w;
  std::optional<v1::RunUpdate> final_update;
  grpc::Status st = m_.watch(req->name(), req->max_rate(), w, final_update);
  if (!st.ok()) return st;
  if (final_update) {
    v1::WatchRunResponse r;
    *r.mutable_update() = *final_update;
    writer->Write(r);
    return grpc::Status::OK;
  }
  v1::WatchRunResponse msg;
  for (;;) {
    if (ctx->IsCancelled()) break;  // client left or deadline passed
    if (!w->pop(msg, std::chrono::milliseconds(200))) {
      if (m_.draining()) break;
      continue;
    }
    if (!writer->Write(msg)) break;
    if (msg.has_update() && terminal(msg.update().state())) {
      m_.unwatch(req->name(), w);
      return grpc::Status::OK;
    }
  }
  m_.unwatch(req->name(), w);
  if (ctx->IsCancelled()) return {grpc::StatusCode::CANCELLED, "watch cancelled"};
  return {grpc::StatusCode::UNAVAILABLE, "the server is draining; watch again after it restarts"};
}

grpc::Status CaptureServiceImpl::GetRunResult(grpc::ServerContext* ctx, const v1::GetRunResultRequest* req,
                                              grpc::ServerWriter<v1::GetRunResultResponse>* writer) {
  RunRecord rec;
  grpc::Status st = m_.finished_record(req->name(), rec);
  if (!st.ok()) return st;
  v1::GetRunResultResponse msg;
  bool ok = true;
  m_.store().read_chunks(rec.id, [&](const std::string& csv) {
    if (ctx->IsCancelled()) return ok = false;
    msg.set_csv(csv);
    return ok = writer->Write(msg);
  });
  if (!ok) return {grpc::StatusCode::CANCELLED, "result stream cancelled"};
  msg.Clear();
  if (!rec.summary.empty()) msg.mutable_summary()->ParseFromString(rec.summary);
  writer->Write(msg);
  return grpc::Status::OK;
}

}  // namespace capture::server
