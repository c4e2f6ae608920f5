#!/usr/bin/python3
"""End to end in a real browser: capture-server + capture-dashboard on
loopback, a submitted run, and Debian's headless Chromium driven over the
DevTools protocol (python3-websocket). Checks that the run appears, the
charts receive points, the arm is drawn and the final state is shown; saves
a screenshot. Once the run is DONE the page shows it whole (its trajectory
from GetRunResult, the time slider), and a page opened afterwards without
?run= shows the newest run, drawn. Then the dashboard survives its own restart
and a server restart: late joiners see where the run stands.

A spatial run (capture-sim's output, served by the dashboard's --replay) is
drawn in 3D: the WebGL canvas is read back and the pixels where the camera
projects the links must be the links' colour, not the background; the
slider moves the arm; the screenshot of that page is dashboard.png.
The layout fits 1400 x 860: the charts are above the fold and the runs table
is not cut off.

The dashboard runs with --tokens and the page is opened once as /?token=...:
everything after (app.js, /api, /events) works from the HttpOnly cookie alone.
The run's scenario name is hostile markup: it must show as text and run nothing."""
import argparse, base64, json, os, shutil, signal, subprocess, sys, tempfile, time, urllib.request
import websocket

ap = argparse.ArgumentParser()
for a in ("--server-bin", "--dashboard-bin", "--ctl-bin", "--scenario", "--work", "--sim-bin", "--spatial-scenario"):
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


def start_dashboard(server_addr, listen="127.0.0.1:0", extra=()):
    return start([a.dashboard_bin, "--listen", listen, "--dds-domain", str(a.domain), "--server", server_addr,
                  "--port-file", f"{a.work}/dash.port", "--tokens", f"{a.work}/tokens", *extra], f"{a.work}/dash.port")


def open_browser(url):
    """Headless Chromium on `url` and a DevTools websocket to its page. WebGL for the 3D view comes
    from SwiftShader (software), as PLATFORM.md says; --disable-gpu would leave none."""
    profile = tempfile.mkdtemp(dir=a.work)
    chrome = subprocess.Popen(["/usr/bin/chromium", "--headless", "--no-sandbox", "--no-first-run",
                               "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                               "--disable-background-networking", "--disable-component-update", "--disable-sync",
                               "--disable-quic", f"--user-data-dir={profile}", "--remote-debugging-port=0",
                               "--window-size=1400,860", url], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs.append(chrome)
    port = wait_file(f"{profile}/DevToolsActivePort", 30).splitlines()[0]
    page = next(t for t in get_json(f"http://127.0.0.1:{port}/json") if t["type"] == "page")
    return chrome, websocket.create_connection(page["webSocketDebuggerUrl"], timeout=10)


def poll(fn, timeout, step=0.2):
    end = time.time() + timeout
    v = fn()
    while not v and time.time() < end:
        time.sleep(step)
        v = fn()
    return v


try:
    server, addr = start_server()
    dash, dash_addr = start_dashboard(addr)
    time.sleep(0.5)  # DDS discovery between server and dashboard
    scenario = json.load(open(a.scenario))
    scenario["name"] = HOSTILE
    hostile_file = f"{a.work}/hostile.json"
    json.dump(scenario, open(hostile_file, "w"))
    chrome, ws = open_browser(f"http://{dash_addr}/?token={TOKEN}")
    msg_id = [0]

    def cdp(method, **params):
        msg_id[0] += 1
        ws.send(json.dumps({"id": msg_id[0], "method": method, "params": params}))
        while True:
            r = json.loads(ws.recv())
            if r.get("id") == msg_id[0]:
                return r.get("result", {})

    def js(expr, wait=False):
        return cdp("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=wait).get("result", {}).get("value")

    # The page as a 1400 x 860 screen shows it.
    cdp("Emulation.setDeviceMetricsOverride", width=1400, height=860, deviceScaleFactor=1, mobile=False)
    # The page is open (and connected) before the run starts: with no ?run= it follows the new run,
    # and the live phase is not lost to a slow browser start.
    assert poll(lambda: js("document.getElementById('conn').textContent") == "(connected)", 30), "the page never connected"
    # Paced at half real time: a 7 s live phase. On a loaded 2-core machine the headless browser
    # draws a frame every few hundred ms and its first lookup of the run's geometry can take a
    # second or more, so a 1.75 s live phase (real time x 2) was at times over before the arm was drawn.
    run = subprocess.run([a.ctl_bin, "--server", addr, "submit", hostile_file, "--realtime-factor", "0.5"],
                         check=True, capture_output=True, text=True).stdout.strip()
    run_id = run.split("/")[1]
    followed = poll(lambda: js("location.search") == f"?run={run_id}", 10, 0.05)
    assert followed, f"the page did not follow the new run: {js('location.search')}"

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
    state = js("document.getElementById('summary-text').dataset.state")
    error_points = js("Number(document.getElementById('error').dataset.points)")
    print("browser saw:", seen, "state", state, "error points", error_points, "status", js("document.getElementById('conn').textContent"))
    assert seen["row"], "the run never appeared in the list"
    assert seen["points"] > 20 and error_points > 20, "the charts received no points"
    assert seen["frames"] > 0, "the arm was never drawn"
    assert seen["final"] and state == "DONE", f"final state not shown ({state})"
    # DONE: the run whole, from GetRunResult: every row of the trajectory charted (more than the live
    # samples the page saw), and a slider over them.
    rows = get_json(f"http://{dash_addr}/api/runs/{run_id}/trajectory", TOKEN)
    whole = poll(lambda: js("Number(document.getElementById('torque').dataset.points)") == len(rows["rows"]), 15)
    slider_max = js("Number(document.getElementById('slider').max)")
    print("whole run:", len(rows["rows"]), "rows of", rows["rows_total"], "slider max", slider_max,
          "mode", js("document.getElementById('mode').textContent"))
    assert whole and slider_max == len(rows["rows"]) - 1, "the finished run was not loaded whole"
    # Layout at 1400 x 860: the charts above the fold, the runs table not cut at the right.
    layout = js("JSON.stringify({error: document.getElementById('error').getBoundingClientRect().bottom,"
                " torque: document.getElementById('torque').getBoundingClientRect().right,"
                " table: document.querySelector('table').scrollWidth - document.querySelector('table').parentElement.clientWidth,"
                " width: innerWidth, height: innerHeight})")
    layout = json.loads(layout)
    print("layout:", layout)
    assert layout["error"] <= 860 and layout["torque"] <= 1400, f"a chart is off the 1400 x 860 screen: {layout}"
    assert layout["table"] <= 0, f"the runs table is cut off: {layout}"
    # Log axis: decades (1e-3 ...), never 1e-0.2. The labels are drawn, so check the tick rule on the page.
    ticks = js("(() => { const t = niceTicks(0, 5, 6); return JSON.stringify(t); })()")
    assert json.loads(ticks) == [0, 1, 2, 3, 4, 5], ticks
    # The table and the summary agree on the end, and an update of the run's running days that arrives
    # late (queued behind samples, or a lookup answered before the end) does not undo it.
    row_cells = f"Array.from(document.querySelector('tr.run[data-id=\"{run_id}\"]').cells).map(c => c.textContent)"
    before = js(row_cells)
    assert before[2] == state == "DONE", f"the runs table says {before[2]}, the summary {state}"
    js(f"onUpdate({{id: '{run_id}', state: 'RUNNING', captured: true, held: false, capture_lost_time: 0}})")
    after = js(row_cells)
    print("runs row at the end:", before, "after a late RUNNING update:", after)
    assert after == before, f"a late update reverted the ended run in the table: {after}"
    assert js("document.getElementById('summary-text').dataset.state") == "DONE"
    shot = cdp("Page.captureScreenshot", format="png")
    open(f"{a.work}/dashboard_planar.png", "wb").write(base64.b64decode(shot["data"]))

    # A page opened after the run ended, without ?run=: the newest run, drawn (not an empty canvas).
    cdp("Page.navigate", url=f"http://{dash_addr}/")
    drawn = poll(lambda: js("Number(document.getElementById('arm').dataset.frames)") or 0, 15)
    where = js("location.search")
    print("opened without ?run=:", where, "arm frames", drawn)
    assert where == f"?run={run_id}" and drawn > 0, "the newest finished run was not shown on a fresh page"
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
    # No page asked for it, yet the run heard over DDS gets its scenario name (GetRun in the background).
    named = poll(lambda: any(r["id"] == run_id and r["scenario"] == HOSTILE for r in get_json(f"http://{dash_addr}/api/runs", TOKEN)), 10)
    assert named, f"the scenario column stays empty for a run only heard over DDS: {get_json(f'http://{dash_addr}/api/runs', TOKEN)}"
    # The server restarts: the dashboard keeps serving and hears the republished state.
    stop(server)
    server, addr = start_server()
    time.sleep(1.0)
    runs = get_json(f"http://{dash_addr}/api/runs", TOKEN)
    assert any(r["id"] == run_id and r["state"] == "DONE" for r in runs), f"after a server restart: {runs}"

    # A spatial run in 3D. First capture-sim's output shown by the dashboard alone (--replay): its
    # trajectory has the link frames of every row.
    spatial_dir = f"{a.work}/spatial"
    subprocess.run([a.sim_bin, "run", a.spatial_scenario, "--out", spatial_dir], check=True, capture_output=True)
    stop(dash)
    dash, dash_addr = start_dashboard(addr, extra=("--replay", spatial_dir))
    sid = "".join(f"{c:02x}" for c in b"spatial")
    traj = get_json(f"http://{dash_addr}/api/runs/{sid}/trajectory", TOKEN)
    assert traj["kind"] == "spatial" and len(traj["frames"]) == len(traj["rows"]), "no link frames for the spatial run"
    # Then the same scenario through capture-server, watched live by a page opened before it starts.
    # The restarted dashboard hears the server once the planar run's transient-local RunEvent arrives.
    heard = poll(lambda: any(r["id"] == run_id and r["state"] == "DONE" for r in get_json(f"http://{dash_addr}/api/runs", TOKEN)), 20)
    assert heard, "the restarted dashboard never heard capture-server over DDS"
    chrome, ws = open_browser(f"http://{dash_addr}/?token={TOKEN}")
    cdp("Emulation.setDeviceMetricsOverride", width=1400, height=860, deviceScaleFactor=1, mobile=False)
    assert poll(lambda: js("document.getElementById('conn').textContent") == "(connected)", 30), "the page never connected"
    run = subprocess.run([a.ctl_bin, "--server", addr, "submit", a.spatial_scenario, "--realtime-factor", "1"],
                         check=True, capture_output=True, text=True).stdout.strip()
    spatial_id = run.split("/")[1]
    assert poll(lambda: js("location.search") == f"?run={spatial_id}", 10, 0.05), "the page did not follow the spatial run"
    live = {"points": 0, "moment": 0, "frames": 0}
    end = time.time() + 60
    while time.time() < end:
        st = js(f"(runs.get('{spatial_id}') || {{}}).state")
        if st in ("DONE", "FAILED", "CANCELLED"):
            break
        if st == "RUNNING" and js("!traj"):  # live only: before the finished run is loaded whole
            live["points"] = max(live["points"], js("Number(document.getElementById('torque').dataset.points)") or 0)
            live["moment"] = max(live["moment"], js("moment[0].length") or 0)
            live["frames"] = max(live["frames"], js("Number(document.getElementById('arm3d').dataset.frames)") or 0)
        time.sleep(0.2)
    print("spatial run live:", live, "state", st)
    if st != "DONE":
        print("capturectl status:", subprocess.run([a.ctl_bin, "--server", addr, "status", run], capture_output=True, text=True).stdout)
    assert st == "DONE", f"the spatial run did not finish ({st})"
    assert live["points"] > 20 and live["moment"] > 20, f"the spatial charts did not fill while the run was live: {live}"
    assert live["frames"] > 0, f"the spatial arm was not drawn live: {live}"
    # DONE: loaded whole from GetRunResult, link frames from its URDF.
    assert poll(lambda: js("!!traj && !!traj.frames"), 20), "the finished spatial run was not loaded with its frames"
    frames3d = js("Number(document.getElementById('arm3d').dataset.frames)")
    webgl = js("!!document.getElementById('arm3d').getContext('webgl') || !!document.getElementById('arm3d').getContext('webgl2')")
    visible = js("getComputedStyle(document.getElementById('arm3d')).display !== 'none' && "
                 "getComputedStyle(document.getElementById('arm')).display === 'none'")
    print("spatial page: 3D frames", frames3d, "webgl", webgl, "3D view shown", visible, js("document.getElementById('conn').textContent"))
    assert frames3d > 0 and visible, "the spatial run was not drawn in 3D"
    assert js("traj.rows.length") == len(traj["rows"]), "the served run and capture-sim's differ in rows"
    # Pixels, not the DOM: read the WebGL canvas back, project each link's midpoint with the page's
    # camera, and count how many of them land on link-coloured (blue) pixels, not the background.
    PIXELS = """(() => {
      const c = document.getElementById('arm3d'), w = c.width, h = c.height, o = document.createElement('canvas');
      o.width = w; o.height = h; const g = o.getContext('2d'); g.drawImage(c, 0, 0);
      const d = g.getImageData(0, 0, w, h).data, bg = [0xf4, 0xf6, 0xfa];
      let other = 0;
      for (let i = 0; i < d.length; i += 4) if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 30) other++;
      const hits = [], P = three.links.filter(m => m.visible).map(m => m.position.clone().project(three.camera));
      for (const p of P) {
        const x = Math.round((p.x + 1) / 2 * w), y = Math.round((1 - p.y) / 2 * h);
        let blue = false, drawn = false;  // the capsule or its 2-pixel neighbourhood (antialiasing)
        for (let dy = -2; dy <= 2; dy++) for (let dx = -2; dx <= 2; dx++) {
          const i = 4 * ((y + dy) * w + x + dx), r = d[i], gg = d[i + 1], b = d[i + 2];
          if (b > r + 25 && b > 60) blue = true;  // the links' blue, lit or shaded
          if (Math.abs(r - bg[0]) + Math.abs(gg - bg[1]) + Math.abs(b - bg[2]) > 30) drawn = true;
        }
        hits.push([blue, drawn, [x, y], Array.from(d.slice(4 * (y * w + x), 4 * (y * w + x) + 3))]);
      }
      return JSON.stringify({other: other / (w * h), links: hits.length, blue: hits.filter(x => x[0]).length,
                             drawn: hits.filter(x => x[1]).length, at: hits.map(x => x.slice(2)),
                             sum: Array.from(d).reduce((s, v, i) => s + v * ((i % 97) + 1), 0)});
    })()"""
    px = json.loads(js(PIXELS))
    print("3D canvas read back:", px)
    assert px["other"] > 0.02, f"the 3D canvas is (almost) all background: {px}"
    # Every link midpoint is drawn on; in blue all but the first (from the base's origin, inside the
    # grey box) and the last (at capture, inside the translucent red target).
    assert px["links"] >= 7 and px["drawn"] == px["links"] and px["blue"] >= px["links"] - 2, \
        f"the links are not where the camera puts them: {px}"
    shot = cdp("Page.captureScreenshot", format="png")
    open(f"{a.work}/dashboard.png", "wb").write(base64.b64decode(shot["data"]))
    # The slider replays the arm: at t = 0 the picture differs from the end.
    js("(() => { const s = document.getElementById('slider'); s.value = '0'; s.dispatchEvent(new Event('input')); })()")
    px0 = json.loads(js(PIXELS))
    t0 = js("document.getElementById('time').textContent")
    print("slider at 0:", t0, px0)
    assert t0 == "0.000" and px0["sum"] != px["sum"] and px0["drawn"] == px0["links"], "the slider did not move the arm"

    # A map campaign (2 x 2 target positions x LSE, LS, 3 s runs) on the server, shown as heat maps:
    # every cell drawn, in the categories' colours, and the figure menu redraws another figure.
    base = json.load(open(a.scenario))
    base["sim"]["duration"] = 3.0
    tx, ty = base["target"]["position"]["x"], base["target"]["position"]["y"]
    map_file = f"{a.work}/map.json"
    json.dump({"base": base, "map": {"x": {"min": tx - 0.2, "max": tx + 0.2, "count": 2},
                                     "y": {"min": ty - 0.2, "max": ty + 0.2, "count": 2},
                                     "solvers": ["LSE", "LS"]}}, open(map_file, "w"))
    sweep = subprocess.run([a.ctl_bin, "--server", addr, "sweep", "submit", map_file],
                           check=True, capture_output=True, text=True).stdout.strip()
    map_id = sweep.split("/")[-1]

    def map_ready():
        try:
            return get_json(f"http://{dash_addr}/api/sweeps/{map_id}/map", TOKEN).get("state") == "DONE"
        except Exception:  # 409 while it runs
            return False
    assert poll(map_ready, 60), f"the map campaign {sweep} did not finish"
    cdp("Page.navigate", url=f"http://{dash_addr}/?map={map_id}")
    cells = poll(lambda: js("Number(document.getElementById('map').dataset.cells)") or 0, 15)
    COLOURS = """(() => {
      const c = document.getElementById('map'), d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      const want = MAP_CATEGORY.map(h => [1, 3, 5].map(k => parseInt(h.substr(k, 2), 16)));
      let n = 0;
      for (let i = 0; i < d.length; i += 4) if (want.some(w => w[0] === d[i] && w[1] === d[i + 1] && w[2] === d[i + 2])) n++;
      return n;
    })()"""
    category_pixels = js(COLOURS)
    print("map view:", js("document.getElementById('map-note').textContent"), "cells drawn", cells,
          "category-coloured pixels", category_pixels)
    assert cells == 8, f"the map's 2 x 2 cells of two solvers were not all drawn: {cells}"
    assert category_pixels > 400, f"the captured/held heat map is not on the canvas: {category_pixels} pixels"
    js("(() => { const f = document.getElementById('map-figure'); f.value = 'capture_time'; f.dispatchEvent(new Event('change')); })()")
    assert js("document.getElementById('map').dataset.figure") == "capture_time", "the figure menu did not redraw"
    ws.close()
    chrome.terminate()
    chrome.wait(timeout=20)
    procs.remove(chrome)
    print(f"dashboard ok: screenshots {a.work}/dashboard.png (3D), {a.work}/dashboard_planar.png")
finally:
    for p in reversed(procs):
        p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
