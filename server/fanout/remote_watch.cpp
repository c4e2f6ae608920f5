// Replica mode: WatchRun of runs other replicas execute, from the store (server/fanout/remote_watch.h).
#include "server/fanout/remote_watch.h"

#include <algorithm>

#include "server/convert.h"

namespace capture::server {

void RemoteWatches::watch(const std::string& id, const std::shared_ptr<Watcher>& w, const RunRecord& r) {
  w->push_update(stored_update(r));
  std::lock_guard lk(mu_);
  auto& rw = remote_[id];
  if (!rw) {
    rw = std::make_shared<Remote>();
    rw->version = r.version;
  }
  rw->watchers.push_back(w);
}

void RemoteWatches::follow(const std::string& id, const std::vector<std::shared_ptr<Watcher>>& ws) {
  std::lock_guard lk(mu_);
  auto& rw = remote_[id];
  if (!rw) rw = std::make_shared<Remote>();  // version -1: the next poll hands the stored row out
  rw->version = -1;
  rw->watchers.insert(rw->watchers.end(), ws.begin(), ws.end());
}

void RemoteWatches::unwatch(const std::string& id, const std::shared_ptr<Watcher>& w) {
  std::lock_guard lk(mu_);
  auto it = remote_.find(id);
  if (it == remote_.end()) return;
  auto& ws = it->second->watchers;
  ws.erase(std::remove(ws.begin(), ws.end(), w), ws.end());
  if (ws.empty()) remote_.erase(it);
}

bool RemoteWatches::poll() {
  std::vector<std::string> ids;
  {
    std::unique_lock lk(mu_);
    if (stopped_) return false;
    cv_.wait_for(lk, every_);
    for (auto& [id, rw] : remote_) ids.push_back(id);
  }
  for (const auto& id : ids) {
    const auto r = store_.get(id);
    if (!r) continue;  // the database is down: the next round asks again
    const v1::RunUpdate u = stored_update(*r);
    std::lock_guard lk(mu_);
    auto it = remote_.find(id);
    if (it == remote_.end() || it->second->version == r->version) continue;
    it->second->version = r->version;
    for (auto& w : it->second->watchers) w->push_update(u);
    if (is_terminal(r->state)) remote_.erase(it);  // the last update is out; unwatch finds nothing
  }
  return true;
}

void RemoteWatches::stop() {
  {
    std::lock_guard lk(mu_);
    stopped_ = true;
  }
  cv_.notify_all();
}

}  // namespace capture::server
