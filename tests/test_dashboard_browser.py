#!/usr/bin/python3
"""End to end in a real browser: capture-server + capture-dashboard on
loopback, a submitted run, and Debian's headless Chromium driven over the
DevTools protocol (python3-websocket). Checks that the run appears, the
charts receive points, the arm is drawn and the final state is shown; saves
a screenshot. Then the dashboard survives its own restart and a server
restart: late joiners see where the run stands.

The dashboard runs with --tokens and the page is opened once as /?token=...:
everything after (app.js, /api, /events) works from the HttpOnly cookie alone.
The run's scenario name is hostile markup: it must show as text and run nothing."""
import argparse, base64, json, os, shutil, signal, subprocess, sys, tempfile, time, urllib.request
import websocket

ap = argparse.ArgumentParser()
for a in ("--server-bin", "--dashboard-bin", "--ctl-bin", "--scenario", "--work"):
    ap.add_argument(a, required=True)
ap.add_argument("--domain", type=int, default=61)
a = ap.parse_args()
shutil.rmtree(a.work, ignore_errors=True)
os.makedirs(a.work)
procs = []
TOKEN = "viewer-token-0123456789"
with open(f"{a.work}/tokens", "w") as f:
    f.write(f"{TOKEN} viewer vera\n")
HOSTILE = '<img src=x onerror="window.__pwned=1"><script>window.__pwned=2</script>&lt;b&gt;'


def wait_file(path, timeout=10):
    end = time.time() + timeout
    while time.time() < end:
        if os.path.exists(path) and open(path).read().strip():
            return open(path).read().strip()
        time.sleep(0.02)
    raise AssertionError(f"{path} never appeared")


def start(args, port_file):
    if os.path.exists(port_file):
        os.remove(port_file)
    p = subprocess.Popen(args)
    procs.append(p)
    return p, wait_file(port_file)


def stop(p):
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=30)
    procs.remove(p)


def get_json(url, token=None):
    req = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"} if token else {})
    return json.loads(urllib.request.urlopen(req, timeout=5).read())


def start_server():
    return start([a.server_bin, "--listen", "127.0.0.1:0", "--data-dir", f"{a.work}/data", "--port-file",
                  f"{a.work}/server.port", "--dds-domain", str(a.domain), "--log-level", "warn"], f"{a.work}/server.port")


def start_dashboard(server_addr, listen="127.0.0.1:0"):
    return start([a.dashboard_bin, "--listen", listen, "--dds-domain", str(a.domain), "--server", server_addr,
                  "--port-file", f"{a.work}/dash.port", "--tokens", f"{a.work}/tokens"], f"{a.work}/dash.port")


try:
    server, addr = start_server()
    dash, dash_addr = start_dashboard(addr)
    time.sleep(0.5)  # DDS discovery between server and dashboard
    scenario = json.load(open(a.scenario))
    scenario["name"] = HOSTILE
    hostile_file = f"{a.work}/hostile.json"
    json.dump(scenario, open(hostile_file, "w"))
    run = subprocess.run([a.ctl_bin, "--server", addr, "submit", hostile_file, "--realtime-factor", "2"],
                         check=True, capture_output=True, text=True).stdout.strip()
    run_id = run.split("/")[1]

    profile = tempfile.mkdtemp(dir=a.work)
    chrome = subprocess.Popen(["/usr/bin/chromium", "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                               "--disable-background-networking", "--disable-component-update", "--disable-sync",
                               "--disable-quic", f"--user-data-dir={profile}", "--remote-debugging-port=0",
                               "--window-size=1400,1000", f"http://{dash_addr}/?run={run_id}&token={TOKEN}"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs.append(chrome)
    port = wait_file(f"{profile}/DevToolsActivePort", 30).splitlines()[0]
    page = next(t for t in get_json(f"http://127.0.0.1:{port}/json") if t["type"] == "page")
    ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=10)
    msg_id = [0]

    def cdp(method, **params):
        msg_id[0] += 1
        ws.send(json.dumps({"id": msg_id[0], "method": method, "params": params}))
        while True:
            r = json.loads(ws.recv())
            if r.get("id") == msg_id[0]:
                return r.get("result", {})

    def js(expr):
        return cdp("Runtime.evaluate", expression=expr, returnByValue=True).get("result", {}).get("value")

    seen = {"row": False, "points": 0, "frames": 0, "final": False}
    end = time.time() + 60
    while time.time() < end and not seen["final"]:
        seen["row"] = seen["row"] or bool(js(f"!!document.querySelector('tr.run[data-id=\"{run_id}\"]')"))
        seen["points"] = max(seen["points"], js("Number(document.getElementById('torque').dataset.points)") or 0)
        seen["frames"] = max(seen["frames"], js("Number(document.getElementById('arm').dataset.frames)") or 0)
        seen["final"] = js("document.getElementById('summary-text').dataset.final === 'true'") or False
        time.sleep(0.2)
    time.sleep(0.5)
    # The hostile name is text in the run list; no element came from it, no script ran.
    shown = js(f"(document.querySelector('tr.run[data-id=\"{run_id}\"]') || {{cells: []}}).cells[1]?.textContent")
    pwned = js("typeof window.__pwned")
    images = js("document.querySelectorAll('img, #runs script').length")
    address = js("location.search")
    print("hostile name shown as:", repr(shown), "window.__pwned:", pwned, "img/script elements:", images, "address:", address)
    assert shown == HOSTILE, f"the scenario name is not shown as text: {shown!r}"
    assert pwned == "undefined" and images == 0, "markup from a scenario name became part of the page"
    assert TOKEN not in address, "the token stayed in the address bar"
    shot = cdp("Page.captureScreenshot", format="png")
    open(f"{a.work}/dashboard.png", "wb").write(base64.b64decode(shot["data"]))
    state = js("document.getElementById('summary-text').dataset.state")
    error_points = js("Number(document.getElementById('error').dataset.points)")
    print("browser saw:", seen, "state", state, "error points", error_points, "status", js("document.getElementById('conn').textContent"))
    assert seen["row"], "the run never appeared in the list"
    assert seen["points"] > 20 and error_points > 20, "the charts received no points"
    assert seen["frames"] > 0, "the arm was never drawn"
    assert seen["final"] and state == "DONE", f"final state not shown ({state})"
    ws.close()
    chrome.terminate()
    chrome.wait(timeout=20)
    procs.remove(chrome)

    # The dashboard restarts: a late joiner still sees the run DONE (transient-local RunEvent).
    stop(dash)
    dash, dash_addr = start_dashboard(addr)
    end = time.time() + 15
    runs = []
    while time.time() < end:
        runs = get_json(f"http://{dash_addr}/api/runs", TOKEN)
        if any(r["id"] == run_id and r["state"] == "DONE" for r in runs):
            break
        time.sleep(0.2)
    assert any(r["id"] == run_id and r["state"] == "DONE" for r in runs), f"after its restart: {runs}"
    # The server restarts: the dashboard keeps serving and hears the republished state.
    stop(server)
    server, addr = start_server()
    time.sleep(1.0)
    runs = get_json(f"http://{dash_addr}/api/runs", TOKEN)
    assert any(r["id"] == run_id and r["state"] == "DONE" for r in runs), f"after a server restart: {runs}"
    print(f"dashboard ok: screenshot {a.work}/dashboard.png")
finally:
    for p in reversed(procs):
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
