#!/usr/bin/python3
"""DDS Security: with the server's stream protected (governance: join access
control, encrypted discovery and data), a reader holding a certificate of
our CA with a subscribe grant receives the samples; a reader whose
certificate comes from another CA, and a reader without security, receive
nothing."""
import argparse, os, re, shutil, signal, subprocess, time

ap = argparse.ArgumentParser()
for o in ("--server-bin", "--ctl-bin", "--scenario", "--source", "--work"):
    ap.add_argument(o, required=True)
a = ap.parse_args()
shutil.rmtree(a.work, ignore_errors=True)
os.makedirs(a.work)
sec = os.path.join(a.work, "sec")
subprocess.run([os.path.join(a.source, "scripts/make-dds-security.sh"), sec], check=True, stdout=subprocess.DEVNULL)
port_file = os.path.join(a.work, "port")
domain = "34"
srv = subprocess.Popen([a.server_bin, "--listen", "127.0.0.1:0", "--port-file", port_file, "--data-dir",
                        os.path.join(a.work, "data"), "--dds-domain", domain, "--dds-config",
                        os.path.join(sec, "cyclonedds-server.xml"), "--log-level", "warn"])
try:
    for _ in range(500):
        if os.path.exists(port_file) and open(port_file).read().strip():
            break
        time.sleep(0.02)
    addr = open(port_file).read().strip()
    run = subprocess.run([a.ctl_bin, "--server", addr, "submit", a.scenario, "--realtime-factor", "1"],
                         check=True, capture_output=True, text=True).stdout.strip()
    watchers = {}
    for who, cfg in (("permitted", os.path.join(sec, "cyclonedds-reader.xml")),
                     ("other CA", os.path.join(sec, "cyclonedds-rogue.xml")),
                     ("no security", os.path.join(a.source, "deploy/cyclonedds-loopback.xml"))):
        out = open(os.path.join(a.work, who.replace(" ", "_") + ".out"), "w")
        watchers[who] = (subprocess.Popen([a.ctl_bin, "--server", addr, "--dds-domain", domain, "--dds-config", cfg,
                                           "watch", run], stdout=out, stderr=subprocess.STDOUT), out.name)
    counts = {}
    for who, (p, path) in watchers.items():
        p.wait(timeout=60)
        counts[who] = len(re.findall(r"^t=", open(path).read(), re.M))
    print("samples received:", counts)
    assert counts["permitted"] > 50, counts
    assert counts["other CA"] == 0 and counts["no security"] == 0, counts
finally:
    srv.send_signal(signal.SIGTERM)
    srv.wait(timeout=30)
