// capture-dashboard: subscribes to the RunState and RunEvent DDS topics and
// serves a live web page on loopback (cpp-httplib, Server-Sent Events).
//
//   capture-dashboard [--listen 127.0.0.1:8080] [--dds-domain 0] [--dds-config F] [--server 127.0.0.1:50051]
//
// Late joiners (a new page, a restarted dashboard, a restarted server) see
// where each run stands: RunEvent is transient-local, keep-last 1 per run.
#include <CLI/CLI.hpp>
#include <grpcpp/grpcpp.h>

#include <atomic>
#include <condition_variable>
#include <csignal>
#include <deque>
#include <map>
#include <mutex>
#include <fstream>
#include <thread>

#include "capture/v1/service.grpc.pb.h"
#include "dashboard_assets.h"
#include "dds/live.h"
#include "scenario/scenario_io.h"
#include "server/auth.h"

// Last: httplib pulls in <resolv.h>, whose macros collide with Eigen names.
#include <httplib.h>

using namespace capture;

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\', o += c;
    else if (static_cast<unsigned char>(c) < 0x20) o += ' ';
    else o += c;
  }
  return o;
}

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  std::string s;
  io::append_double(s, v);
  return s;
}

const char* state_name(capture_v1_RunStateKind k) {
  switch (k) {
    case capture_v1_QUEUED: return "QUEUED";
    case capture_v1_RUNNING: return "RUNNING";
    case capture_v1_DONE: return "DONE";
    case capture_v1_FAILED: return "FAILED";
    case capture_v1_CANCELLED: return "CANCELLED";
    default: return "UNKNOWN";
  }
}

const char* phase_name(capture_v1_Phase p) {
  return p == capture_v1_APPROACH ? "APPROACH" : p == capture_v1_HOLD ? "HOLD" : p == capture_v1_CAPTURED ? "CAPTURED" : "-";
}

struct RunView {
  std::string id, scenario, state = "UNKNOWN", failure, geometry, update_json, last_json;
  bool captured = false;
  double capture_time = 0, max_torque = 0, drift = 0;
  long seq = 0;
  std::deque<std::array<double, 5>> history;  ///< t, reaction torque, err_pos, ee_x, ee_y
  double last_push_t = -1e9;
};

/// Server-Sent Events fan-out with a bounded queue per page.
class Hub {
 public:
  struct Client {
    std::mutex mu;
    std::condition_variable cv;
    std::deque<std::string> q;
  };
  std::shared_ptr<Client> join() {
    auto c = std::make_shared<Client>();
    std::lock_guard lk(mu_);
    clients_.push_back(c);
    return c;
  }
  void leave(const std::shared_ptr<Client>& c) {
    std::lock_guard lk(mu_);
    clients_.erase(std::remove(clients_.begin(), clients_.end(), c), clients_.end());
  }
  void send(const std::string& event, const std::string& data) {
    const std::string msg = "event: " + event + "\ndata: " + data + "\n\n";
    std::lock_guard lk(mu_);
    for (auto& c : clients_) {
      std::lock_guard clk(c->mu);
      if (c->q.size() < 2000) c->q.push_back(msg);  // a stalled page loses samples, never blocks DDS
      c->cv.notify_one();
    }
  }

 private:
  std::mutex mu_;
  std::vector<std::shared_ptr<Client>> clients_;
};

class Dashboard {
 public:
  Dashboard(std::string server, std::string token) : server_(std::move(server)), token_(std::move(token)) {
    if (!server_.empty())
      stub_ = v1::CaptureService::NewStub(grpc::CreateChannel(server_, grpc::InsecureChannelCredentials()));
  }
  Hub hub;

  void on_state(const capture_v1_RunState& s) {
    std::string json;
    {
      std::lock_guard lk(mu_);
      RunView& r = view(s.run_id);
      r.history.push_back({s.t, s.reaction[0], s.err_pos, s.ee_position[0], s.ee_position[1]});
      if (r.history.size() > 3000) r.history.pop_front();
      std::string q = "[";
      for (uint32_t i = 0; i < s.q._length; ++i) q += (i ? "," : "") + num(s.q._buffer[i]);
      q += "]";
      r.last_json = "{\"id\":\"" + esc(s.run_id) + "\",\"t\":" + num(s.t) + ",\"phase\":\"" + phase_name(s.phase) +
                    "\",\"base\":[" + num(s.base_pose[0]) + "," + num(s.base_pose[1]) + "," + num(s.base_pose[2]) +
                    "],\"q\":" + q + ",\"ee\":[" + num(s.ee_position[0]) + "," + num(s.ee_position[1]) + "],\"target\":[" +
                    num(s.target_position[0]) + "," + num(s.target_position[1]) + "],\"reaction_torque\":" +
                    num(s.reaction[0]) + ",\"err_pos\":" + num(s.err_pos) + ",\"err_vel\":" + num(s.err_vel) + "}";
      json = r.last_json;
      if (s.t - r.last_push_t < 0.04 && s.phase != capture_v1_CAPTURED) return;  // pages get <= 25 Hz per run
      r.last_push_t = s.t;
    }
    hub.send("state", json);
  }

  void on_event(const capture_v1_RunEvent& e) {
    std::string json;
    {
      std::lock_guard lk(mu_);
      RunView& r = view(e.run_id);
      r.state = state_name(e.state);
      r.captured = e.captured;
      r.capture_time = e.capture_time;
      r.max_torque = e.max_abs_reaction_torque;
      r.drift = e.base_attitude_drift;
      r.failure = e.failure;
      r.update_json = update_json(r, e.kind);
      json = r.update_json;
    }
    hub.send("run", json);
  }

  std::string runs_json() {
    std::lock_guard lk(mu_);
    std::string o = "[";
    bool first = true;
    for (auto& [id, r] : runs_) {
      o += (first ? "" : ",") + (r.update_json.empty() ? update_json(r, "") : r.update_json);
      first = false;
    }
    return o + "]";
  }

  /// One run: its latest update, its last sample, the history and the arm geometry.
  std::string run_json(const std::string& id) {
    std::string geometry, scenario;
    {
      std::lock_guard lk(mu_);
      auto it = runs_.find(id);
      if (it != runs_.end()) geometry = it->second.geometry;
    }
    if (geometry.empty() && stub_) fetch_geometry(id, geometry, scenario);
    std::lock_guard lk(mu_);
    RunView& r = view(id);
    if (!geometry.empty()) r.geometry = geometry;
    if (!scenario.empty() && r.scenario != scenario) {
      r.scenario = scenario;
      if (!r.update_json.empty()) r.update_json = update_json(r, "");
    }
    std::string h = "[";
    for (std::size_t i = 0; i < r.history.size(); ++i) {
      const auto& p = r.history[i];
      h += (i ? ",[" : "[") + num(p[0]) + "," + num(p[1]) + "," + num(p[2]) + "," + num(p[3]) + "," + num(p[4]) + "]";
    }
    h += "]";
    return "{\"id\":\"" + esc(id) + "\",\"geometry\":" + (r.geometry.empty() ? "null" : r.geometry) + ",\"update\":" +
           (r.update_json.empty() ? "null" : r.update_json) + ",\"last\":" + (r.last_json.empty() ? "null" : r.last_json) +
           ",\"history\":" + h + "}";
  }

 private:
  RunView& view(const std::string& id) {
    auto [it, inserted] = runs_.try_emplace(id);
    if (inserted) {
      it->second.id = id;
      it->second.seq = ++seq_;
    }
    return it->second;
  }
  std::string update_json(const RunView& r, const std::string& kind) {
    return "{\"id\":\"" + esc(r.id) + "\",\"seq\":" + std::to_string(r.seq) + ",\"scenario\":\"" + esc(r.scenario) +
           "\",\"state\":\"" + r.state + "\",\"kind\":\"" + esc(kind) + "\",\"captured\":" + (r.captured ? "true" : "false") +
           ",\"capture_time\":" + num(r.capture_time) + ",\"max_abs_reaction_torque\":" + num(r.max_torque) +
           ",\"base_attitude_drift\":" + num(r.drift) + ",\"failure\":\"" + esc(r.failure) + "\"}";
  }
  void fetch_geometry(const std::string& id, std::string& geometry, std::string& scenario) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
    if (!token_.empty()) ctx.AddMetadata("authorization", "Bearer " + token_);
    v1::GetRunRequest req;
    req.set_name("runs/" + id);
    v1::Run run;
    if (!stub_->GetRun(&ctx, req, &run).ok()) return;
    const auto& rb = run.scenario().robot();
    geometry = "{\"mount\":[" + num(rb.base().mount().x()) + "," + num(rb.base().mount().y()) + "],\"lengths\":[";
    for (int i = 0; i < rb.links_size(); ++i) geometry += (i ? "," : "") + num(rb.links(i).length());
    geometry += "]}";
    scenario = run.scenario_name();
  }

  std::string server_, token_;
  std::unique_ptr<v1::CaptureService::Stub> stub_;
  std::mutex mu_;
  std::map<std::string, RunView> runs_;
  long seq_ = 0;
};

std::atomic<bool> g_stop{false};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"capture-dashboard: a live web view of capture runs, fed by DDS"};
  std::string listen = "127.0.0.1:8080", dds_config, server = "127.0.0.1:50051", port_file;
  int domain = 0;
  app.add_option("--listen", listen, "HTTP address (loopback by default)")->capture_default_str();
  app.add_option("--dds-domain", domain, "DDS domain of the server")->check(CLI::Range(0, 230))->capture_default_str();
  app.add_option("--dds-config", dds_config, "Cyclone DDS XML config (default: loopback only)");
  app.add_option("--server", server, "capture-server, for run geometry and names ('' to skip)")->capture_default_str();
  app.add_option("--port-file", port_file, "write the bound host:port here once serving");
  std::string tokens_file, token;
  app.add_option("--tokens", tokens_file, "tokens file (as capture-server's): pages need a viewer token or better");
  app.add_option("--server-token", token, "bearer token for GetRun on capture-server (env CAPTURE_TOKEN)");
  CLI11_PARSE(app, argc, argv);
  if (token.empty())
    if (const char* env = std::getenv("CAPTURE_TOKEN")) token = env;
  std::unique_ptr<server::Auth> auth = std::make_unique<server::Auth>();
  {
    std::string e;
    if (!tokens_file.empty() && !(auth = server::Auth::load(tokens_file, e))) {
      std::fprintf(stderr, "capture-dashboard: %s\n", e.c_str());
      return 1;
    }
  }
  const std::string lhost = listen.substr(0, listen.rfind(':'));
  const bool loopback = lhost == "127.0.0.1" || lhost == "localhost" || lhost == "::1" || lhost.rfind("127.", 0) == 0;
  if (!loopback && !auth->enabled()) {
    std::fprintf(stderr, "capture-dashboard: %s is not loopback: give --tokens (viewer role or better)\n", listen.c_str());
    return 2;
  }

  std::string err, cfg;
  if (!dds_config.empty() && (cfg = dds::read_config(dds_config, err)).empty()) {
    std::fprintf(stderr, "capture-dashboard: %s\n", err.c_str());
    return 1;
  }
  auto p = dds::Participant::create(domain, cfg, err);
  if (!p) {
    std::fprintf(stderr, "capture-dashboard: DDS: %s\n", err.c_str());
    return 1;
  }
  Dashboard dash(server, token);
  const dds_entity_t states = p->make_state_reader({}, 64);
  const dds_entity_t events = p->make_event_reader();
  std::thread dds_thread([&] {
    void* buf[64];
    dds_sample_info_t info[64];
    while (!g_stop) {
      for (auto& b : buf) b = nullptr;
      int n = dds_take(events, buf, info, 64, 64);
      for (int i = 0; i < n; ++i)
        if (info[i].valid_data) dash.on_event(*static_cast<const capture_v1_RunEvent*>(buf[i]));
      if (n > 0) dds_return_loan(events, buf, n);
      for (auto& b : buf) b = nullptr;
      n = dds_take(states, buf, info, 64, 64);
      for (int i = 0; i < n; ++i)
        if (info[i].valid_data) dash.on_state(*static_cast<const capture_v1_RunState*>(buf[i]));
      if (n > 0) dds_return_loan(states, buf, n);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  });

  httplib::Server http;
  // With tokens, every request needs one of at least the viewer role:
  // `Authorization: Bearer TOKEN`, or `?token=TOKEN` (EventSource cannot set headers).
  http.set_pre_routing_handler([&](const httplib::Request& req, httplib::Response& res) {
    if (!auth->enabled() || req.path == "/healthz") return httplib::Server::HandlerResponse::Unhandled;
    std::string t = req.get_param_value("token");
    const std::string h = req.get_header_value("Authorization");
    if (t.empty() && h.rfind("Bearer ", 0) == 0) t = h.substr(7);
    server::Identity who;
    if (auth->check(t, who)) return httplib::Server::HandlerResponse::Unhandled;  // every role may view
    res.status = 401;
    res.set_content("a viewer token is required: ?token=... or Authorization: Bearer ...\n", "text/plain");
    return httplib::Server::HandlerResponse::Handled;
  });
  http.Get("/", [](const httplib::Request&, httplib::Response& res) { res.set_content(dashboard::kIndexHtml, "text/html"); });
  http.Get("/app.js", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(dashboard::kAppJs, "application/javascript");
  });
  http.Get("/api/runs", [&](const httplib::Request&, httplib::Response& res) { res.set_content(dash.runs_json(), "application/json"); });
  http.Get(R"(/api/runs/([0-9a-f]{1,64}))", [&](const httplib::Request& req, httplib::Response& res) {
    res.set_content(dash.run_json(req.matches[1]), "application/json");
  });
  http.Get("/healthz", [](const httplib::Request&, httplib::Response& res) { res.set_content("ok\n", "text/plain"); });
  http.Get("/events", [&](const httplib::Request&, httplib::Response& res) {
    auto client = dash.hub.join();
    res.set_header("Cache-Control", "no-cache");
    res.set_chunked_content_provider(
        "text/event-stream",
        [client](std::size_t, httplib::DataSink& sink) {
          std::deque<std::string> batch;
          {
            std::unique_lock lk(client->mu);
            client->cv.wait_for(lk, std::chrono::seconds(5), [&] { return !client->q.empty() || g_stop; });
            batch.swap(client->q);
          }
          if (g_stop) return false;
          if (batch.empty()) batch.push_back(": keepalive\n\n");
          for (const auto& m : batch)
            if (!sink.write(m.data(), m.size())) return false;
          return true;
        },
        [&dash, client](bool) { dash.hub.leave(client); });
  });
  const auto colon = listen.rfind(':');
  const std::string host = listen.substr(0, colon);
  int port = std::atoi(listen.c_str() + colon + 1);
  if (port == 0) port = http.bind_to_any_port(host);
  else if (!http.bind_to_port(host, port)) port = -1;
  if (port <= 0) {
    std::fprintf(stderr, "capture-dashboard: cannot listen on %s\n", listen.c_str());
    g_stop = true;
    dds_thread.join();
    return 1;
  }
  if (!port_file.empty()) {
    std::ofstream(port_file + ".tmp") << host << ":" << port << "\n";
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }
  std::fprintf(stderr, "capture-dashboard: http://%s:%d/ (DDS domain %d)\n", host.c_str(), port, domain);
  static httplib::Server* g_http = &http;
  std::signal(SIGTERM, [](int) { g_stop = true; g_http->stop(); });
  std::signal(SIGINT, [](int) { g_stop = true; g_http->stop(); });
  http.listen_after_bind();
  g_stop = true;
  dds_thread.join();
  return 0;
}
