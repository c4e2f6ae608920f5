#!/usr/bin/python3
"""A client in another language: Debian's python3-grpcio, with stubs
generated from proto/ at test time, submits a run, waits, fetches it and
checks the result against the server's own summary."""
import argparse, json, os, subprocess, sys, tempfile, time

ap = argparse.ArgumentParser()
ap.add_argument("--server-bin", required=True)
ap.add_argument("--proto-dir", required=True)
ap.add_argument("--scenario", required=True)
ap.add_argument("--work", required=True)
a = ap.parse_args()
os.makedirs(a.work, exist_ok=True)
gen = tempfile.mkdtemp(dir=a.work)
# Debian's grpc_tools bundles a protoc too old for proto3 `optional`: use the
# system protoc (3.21) with gRPC's Python plugin, both from Debian packages.
for p in ["capture/v1/scenario.proto", "capture/v1/sweep.proto", "capture/v1/service.proto"]:
    subprocess.run(["/usr/bin/protoc", "-I", a.proto_dir, "--python_out", gen, "--grpc_out", gen,
                    "--plugin=protoc-gen-grpc=/usr/bin/grpc_python_plugin", p], check=True)
sys.path.insert(0, gen)
import grpc  # noqa: E402
from google.protobuf import json_format  # noqa: E402
from capture.v1 import scenario_pb2, service_pb2, service_pb2_grpc  # noqa: E402

data = os.path.join(a.work, "data")
port_file = os.path.join(a.work, "port")
if os.path.exists(port_file):
    os.remove(port_file)
srv = subprocess.Popen([a.server_bin, "--listen", "127.0.0.1:0", "--data-dir", data, "--port-file", port_file,
                        "--dds-domain", "-1", "--log-level", "warn"])
try:
    for _ in range(500):
        if os.path.exists(port_file):
            break
        time.sleep(0.01)
    addr = open(port_file).read().strip()
    channel = grpc.insecure_channel(addr)
    stub = service_pb2_grpc.CaptureServiceStub(channel)
    sc = json_format.Parse(open(a.scenario).read(), scenario_pb2.Scenario())
    run = stub.SubmitScenario(service_pb2.SubmitScenarioRequest(scenario=sc, request_id="py-1"), timeout=10)
    assert run.name.startswith("runs/"), run
    while True:
        r = stub.GetRun(service_pb2.GetRunRequest(name=run.name), timeout=10)
        if r.state in (service_pb2.Run.DONE, service_pb2.Run.FAILED, service_pb2.Run.CANCELLED):
            break
        time.sleep(0.05)
    assert r.state == service_pb2.Run.DONE, r
    csv, summary = b"", None
    for msg in stub.GetRunResult(service_pb2.GetRunResultRequest(name=run.name), timeout=30):
        if msg.HasField("summary"):
            summary = msg.summary
        else:
            csv += msg.csv
    lines = csv.decode().splitlines()
    header = lines[0].split(",")
    assert header[0] == "t" and "reaction_torque" in header, header
    last = dict(zip(header, map(float, lines[-1].split(","))))
    assert summary.captured and abs(summary.final_time - last["t"]) < 1e-12, (summary, last["t"])
    assert summary.max_abs_reaction_torque < 1e-6, summary.max_abs_reaction_torque
    try:
        stub.CancelRun(service_pb2.CancelRunRequest(name=run.name), timeout=10)
        raise AssertionError("cancel of a finished run succeeded")
    except grpc.RpcError as e:
        assert e.code() == grpc.StatusCode.FAILED_PRECONDITION, e
    channel.close()  # an open connection would hold the server's shutdown for its grace period
    print(f"python client: {run.name} DONE, {len(lines) - 1} rows, captured at {summary.capture_time} s")
finally:
    srv.terminate()
    srv.wait(timeout=30)
