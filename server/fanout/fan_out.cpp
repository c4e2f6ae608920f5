// The run loop's side of the WatchRun fan-out (server/fanout/fan_out.h).
#include "server/fanout/fan_out.h"

namespace capture::server {

bool SampleFanOut::due(long step) {
  watchers_.refresh(copy_, seen_);
  bool wanted = false;
  for (auto& w : copy_) wanted = wanted || w->wants(step);
  if (!wanted) return false;
  // However high a reader's max_rate, an unpaced (or fast-paced) run builds at most
  // kMaxWallRate samples per wall second: a viewer cannot add work to every step.
  const auto now = std::chrono::steady_clock::now();
  if (now < next_) return false;
  next_ = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / kMaxWallRate));
  return true;
}

void SampleFanOut::push(const std::shared_ptr<v1::StateSample>& p, long step) {
  const std::size_t bytes = p->ByteSizeLong() + sizeof(v1::StateSample);
  for (auto& w : copy_) w->push_sample(p, bytes, step);
}

}  // namespace capture::server
