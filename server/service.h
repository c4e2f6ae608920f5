// The gRPC face of the run manager: capture.v1.CaptureService.
#pragma once

#include "capture/v1/service.grpc.pb.h"
#include "auth/grpc_auth.h"
#include "server/run_manager.h"
#include "server/stream_limits.h"

namespace capture::server {

class CaptureServiceImpl final : public v1::CaptureService::Service {
 public:
  CaptureServiceImpl(RunManager& m, const Auth& auth, StreamLimits limits = {}) : m_(m), auth_(auth), streams_(limits) {}

  grpc::Status SubmitScenario(grpc::ServerContext*, const v1::SubmitScenarioRequest*, v1::Run*) override;
  grpc::Status ValidateScenario(grpc::ServerContext*, const v1::ValidateScenarioRequest*,
                                v1::ValidateScenarioResponse*) override;
  grpc::Status GetRun(grpc::ServerContext*, const v1::GetRunRequest*, v1::Run*) override;
  grpc::Status ListRuns(grpc::ServerContext*, const v1::ListRunsRequest*, v1::ListRunsResponse*) override;
  grpc::Status CancelRun(grpc::ServerContext*, const v1::CancelRunRequest*, v1::Run*) override;
  grpc::Status WatchRun(grpc::ServerContext*, const v1::WatchRunRequest*,
                        grpc::ServerWriter<v1::WatchRunResponse>*) override;
  grpc::Status GetRunResult(grpc::ServerContext*, const v1::GetRunResultRequest*,
                            grpc::ServerWriter<v1::GetRunResultResponse>*) override;
  // Sweeps (campaigns).
  grpc::Status SubmitSweep(grpc::ServerContext*, const v1::SubmitSweepRequest*, v1::SweepRun*) override;
  grpc::Status GetSweep(grpc::ServerContext*, const v1::GetSweepRequest*, v1::SweepRun*) override;
  grpc::Status ListSweeps(grpc::ServerContext*, const v1::ListSweepsRequest*, v1::ListSweepsResponse*) override;
  grpc::Status CancelSweep(grpc::ServerContext*, const v1::CancelSweepRequest*, v1::SweepRun*) override;
  grpc::Status WatchSweep(grpc::ServerContext*, const v1::WatchSweepRequest*,
                          grpc::ServerWriter<v1::WatchSweepResponse>*) override;

 private:
  /// Authenticates the caller and checks the role an action needs.
  grpc::Status allow(grpc::ServerContext* ctx, Role min, const char* action, Identity& who) const;
  /// The stream counters for a stream's last message.
  v1::StreamStats stats(long dropped_samples, long dropped_updates) const;
  RunManager& m_;
  const Auth& auth_;
  StreamLimiter streams_;  ///< WatchRun + GetRunResult
};

}  // namespace capture::server
