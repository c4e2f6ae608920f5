"""capture.Client: a Python client of capture-server.

Speaks the gRPC API of proto/capture/v1/service.proto through the stubs the
build generates from proto/ (capture.v1.service_pb2_grpc, Debian's protoc and
gRPC Python plugin). Authentication and TLS as capturectl: a bearer token in
the `authorization` metadata (argument or env CAPTURE_TOKEN), TLS with a CA
file and optionally a client certificate and key (mTLS).

    c = capture.Client("127.0.0.1:50051")
    run = c.submit("scenarios/paper_t1_45deg_free_shape_lse.json")
    for m in c.watch(run.id):          # updates and samples until the final update
        ...
    traj, summary = c.result(run.id)    # as capture.simulate: arrays by CSV column, summary dict

Every call has a deadline (`timeout`, seconds; streams: `stream_timeout`).
gRPC errors become CaptureError (status code and the server's message);
INVALID_ARGUMENT on a scenario is InvalidScenario, with the violations as
(field, rule) pairs. Results are plain dicts with attribute access (Record).
"""
from __future__ import annotations

import json
import math
import numbers
import os
from typing import Any, Iterator

import grpc
import numpy as np
from google.protobuf import json_format

from . import _core
from ._errors import ScenarioError, Violation
from .v1 import scenario_pb2, service_pb2, service_pb2_grpc

__all__ = ["Client", "CaptureError", "InvalidScenario", "Record", "scenario_message", "parse_trajectory_csv",
           "summary_dict"]

_MAX_MESSAGE_BYTES = 4 << 20  # the server's limit (docs/service.md)
_MAX_TIMEOUT = 1e8  # [s] (about 3 years): from about 1e10 s on, gRPC's deadline overflows (DEADLINE_EXCEEDED at once)


def _timeout(value, name: str = "timeout") -> float:
    """A deadline [s]: a finite number in (0, 1e8], else ValueError naming it (never clamped: a NaN or 1e300
    deadline made every call end DEADLINE_EXCEEDED at once)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name}: expected a number of seconds, got {type(value).__name__}")
    t = float(value)
    if not (math.isfinite(t) and 0 < t <= _MAX_TIMEOUT):
        raise ValueError(f"{name}: must be a finite number of seconds in (0, {_MAX_TIMEOUT:g}], got {value!r}")
    return t


_TERMINAL = ("DONE", "FAILED", "CANCELLED")


class CaptureError(Exception):
    """A call the server (or the transport) refused: `code` (grpc.StatusCode),
    `code_name` ("NOT_FOUND", ...) and `message`, the server's text."""

    def __init__(self, code: grpc.StatusCode, message: str, call: str = ""):
        self.code = code
        self.code_name = code.name if code is not None else "UNKNOWN"
        self.message = message
        self.call = call
        Exception.__init__(self, f"{call + ': ' if call else ''}{self.code_name}: {message}")


class InvalidScenario(CaptureError, ScenarioError):
    """A scenario refused by validation (the server's INVALID_ARGUMENT, or a
    local JSON parse error); also a capture.ScenarioError, as the bindings
    raise. `violations`: [Violation(field, rule)], e.g.
    ("scenario.robot.links[1].mass", "must be > 0, got -1"); `field` and
    `rule` are the first one's."""

    def __init__(self, message: str, violations: list[tuple[str, str]], call: str = "",
                 code: grpc.StatusCode = grpc.StatusCode.INVALID_ARGUMENT):
        CaptureError.__init__(self, code, message, call)
        self.violations = [Violation(f, r) for f, r in violations]
        self.field = violations[0][0] if violations else ""
        self.rule = violations[0][1] if violations else ""


class Record(dict):
    """A dict (proto field names as keys, enums as names) whose keys also read
    as attributes: run["state"] == run.state."""

    def __getattr__(self, name: str) -> Any:
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


def _violations(message: str) -> list[tuple[str, str]]:
    """"scenario is invalid: a.b: rule; c: rule" -> [("a.b", "rule"), ("c", "rule")]."""
    text = message
    for prefix in ("scenario is invalid: ", "invalid request: ", "sweep is invalid: "):
        if text.startswith(prefix):
            text = text[len(prefix):]
            break
    out = []
    for part in text.split("; "):
        field, sep, rule = part.partition(": ")
        if sep and field and " " not in field:
            out.append((field, rule))
    return out


def _record(msg, ints_as_numbers: bool = True) -> Record:
    d = json_format.MessageToDict(msg, preserving_proto_field_name=True, including_default_value_fields=True)
    if ints_as_numbers:
        _int64_to_int(msg.DESCRIPTOR, d)
    return Record(d)


def _int64_to_int(desc, d: dict) -> None:
    """proto3 JSON writes 64-bit integers as strings; give them back as ints."""
    from google.protobuf.descriptor import FieldDescriptor as F
    i64 = (F.TYPE_INT64, F.TYPE_UINT64, F.TYPE_SINT64, F.TYPE_FIXED64, F.TYPE_SFIXED64)
    for f in desc.fields:
        if f.name not in d:
            continue
        v = d[f.name]
        if f.type in i64:
            d[f.name] = [int(x) for x in v] if isinstance(v, list) else int(v)
        elif f.type == F.TYPE_MESSAGE and f.message_type.full_name.startswith("capture."):
            for sub in (v if isinstance(v, list) else [v]):
                if isinstance(sub, dict):
                    _int64_to_int(f.message_type, sub)


def summary_dict(summary: "scenario_pb2.RunSummary") -> dict:
    """The summary as a dict: the JSON of capture-sim's summary.json
    (proto field names, default values printed), parsed by json.loads."""
    return json_format.MessageToDict(summary, preserving_proto_field_name=True, including_default_value_fields=True)


def parse_trajectory_csv(text: str | bytes) -> dict[str, np.ndarray]:
    """trajectory.csv -> {column: float64 array}, in column order. The file's
    numbers are the shortest decimals that parse back to the same doubles,
    and float() parses correctly rounded: the arrays hold the engine's bits."""
    if isinstance(text, bytes):
        text = text.decode()
    header, _, body = text.partition("\n")
    names = header.strip().split(",")
    rows = [line.split(",") for line in body.splitlines() if line]
    data = np.array([[float(x) for x in r] for r in rows], dtype=np.float64).reshape(len(rows), len(names))
    return {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)}


def _resolve_urdf_file(sc: "scenario_pb2.Scenario", scenario_dir: str | None, robots: str | None) -> None:
    """robot.urdf_file -> robot.urdf (the file's text) by the C++ io::resolve_urdf_file, the code
    capturectl and capture-sim run (the scenario's folder, the working directory for a dict or
    JSON text, then the robot library, capture._core.robots_dir); a broken rule is InvalidScenario
    naming robot.urdf_file. The server never reads paths."""
    if not sc.robot.HasField("urdf_file"):
        return
    try:
        data = _core._resolve_urdf_file(sc.SerializeToString(), scenario_dir or ".", robots)
    except ScenarioError as e:
        raise InvalidScenario(str(e), [(v.field, v.rule) for v in e.violations]) from None
    sc.Clear()
    sc.ParseFromString(data)


def scenario_message(scenario, robots: str | None = None) -> "scenario_pb2.Scenario":
    """A capture.v1.Scenario from a dict, JSON text, a path (str or PathLike)
    or a Scenario message (copied). robot.urdf_file is inlined. Unknown fields
    and enum values are InvalidScenario, as the server and capture-sim say."""
    scenario_dir = None
    if isinstance(scenario, scenario_pb2.Scenario):
        sc = scenario_pb2.Scenario()
        sc.CopyFrom(scenario)
    else:
        if isinstance(scenario, dict):
            text = json.dumps(scenario)
        elif isinstance(scenario, (str, os.PathLike)) and not str(scenario).lstrip().startswith("{"):
            path = os.fspath(scenario)
            with open(path, encoding="utf-8") as f:
                text = f.read()
            scenario_dir = os.path.dirname(os.path.abspath(path))
        elif isinstance(scenario, (str, bytes)):
            text = scenario.decode() if isinstance(scenario, bytes) else scenario
        else:
            raise TypeError(f"scenario: a dict, JSON text, a path or a capture.v1.Scenario, got {type(scenario).__name__}")
        sc = scenario_pb2.Scenario()
        try:
            json_format.Parse(text, sc)
        except json_format.ParseError as e:
            raise InvalidScenario(f"invalid scenario JSON: {e}", [("scenario", str(e))]) from None
    _resolve_urdf_file(sc, scenario_dir, robots)
    return sc


def _run_name(run) -> str:
    """"runs/ID", from "runs/ID", "ID" or a Run record."""
    if isinstance(run, dict):
        run = run["name"]
    run = str(run)
    return run if run.startswith("runs/") else "runs/" + run


def _sweep_name(sweep) -> str:
    if isinstance(sweep, dict):
        sweep = sweep["name"]
    sweep = str(sweep)
    return sweep if sweep.startswith("sweeps/") else "sweeps/" + sweep


def _tls_credentials(tls) -> grpc.ChannelCredentials:
    """tls: True (system roots), a CA file path, or a dict {ca, cert, key}
    (paths, PEM), as capturectl's --tls-ca/--tls-cert/--tls-key."""
    def pem(path):
        if path is None:
            return None
        with open(path, "rb") as f:
            return f.read()
    if tls is True:
        return grpc.ssl_channel_credentials()
    if isinstance(tls, (str, os.PathLike)):
        return grpc.ssl_channel_credentials(root_certificates=pem(tls))
    if isinstance(tls, dict):
        unknown = set(tls) - {"ca", "cert", "key"}
        if unknown:
            raise ValueError(f"tls: unknown keys {sorted(unknown)} (ca, cert, key)")
        if ("cert" in tls) != ("key" in tls):
            raise ValueError("tls: cert and key go together (mTLS)")
        return grpc.ssl_channel_credentials(root_certificates=pem(tls.get("ca")), private_key=pem(tls.get("key")),
                                            certificate_chain=pem(tls.get("cert")))
    raise TypeError(f"tls: True, a CA file path or a dict with ca/cert/key, got {type(tls).__name__}")


class Client:
    """A connection to capture-server.

    address: "host:port" (as capturectl --server). token: the bearer token
    (default env CAPTURE_TOKEN; None and unset: no token). tls: None
    (plaintext), True (system CAs), a CA file, or {"ca": ..., "cert": ...,
    "key": ...}. timeout: the deadline of each unary call [s];
    stream_timeout: of WatchRun and GetRunResult streams [s]. Use as a
    context manager, or close(): an open connection holds a server's
    shutdown for its grace period."""

    def __init__(self, address: str, token: str | None = None, tls=None, timeout: float = 30.0,
                 stream_timeout: float = 3600.0, robots: str | None = None):
        if token is None:
            token = os.environ.get("CAPTURE_TOKEN") or None
        self.address = address
        self.timeout = _timeout(timeout)
        self.stream_timeout = _timeout(stream_timeout, "stream_timeout")
        self.robots = robots
        self._metadata = (("authorization", "Bearer " + token),) if token else ()
        options = [("grpc.max_receive_message_length", _MAX_MESSAGE_BYTES),
                   ("grpc.max_send_message_length", _MAX_MESSAGE_BYTES),
                   ("grpc.keepalive_time_ms", 20000), ("grpc.keepalive_timeout_ms", 10000)]
        if tls is None or tls is False:
            self._channel = grpc.insecure_channel(address, options=options)
        else:
            self._channel = grpc.secure_channel(address, _tls_credentials(tls), options=options)
        self._stub = service_pb2_grpc.CaptureServiceStub(self._channel)

    # ------------------------------------------------------------ plumbing
    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"capture.Client({self.address!r})"

    def _unary(self, name: str, request, timeout: float | None = None):
        timeout = self.timeout if timeout is None else _timeout(timeout)
        try:
            return getattr(self._stub, name)(request, timeout=timeout, metadata=self._metadata)
        except grpc.RpcError as e:
            raise _error(e, name) from None

    def _stream(self, name: str, request, timeout: float | None):
        timeout = self.stream_timeout if timeout is None else _timeout(timeout)
        call = getattr(self._stub, name)(request, timeout=timeout, metadata=self._metadata)
        try:
            yield from call
        except grpc.RpcError as e:
            raise _error(e, name) from None
        finally:
            call.cancel()  # a consumer that stops early ends the stream on the server too

    # ------------------------------------------------------------ runs
    def submit(self, scenario, request_id: str | None = None, timeout: float | None = None) -> Record:
        """Validates, stores and queues a scenario (dict, JSON text, path or
        Scenario message). request_id makes retries idempotent. Returns the
        Run, with `id` added."""
        req = service_pb2.SubmitScenarioRequest(scenario=scenario_message(scenario, self.robots),
                                                request_id=request_id or "")
        return _run(self._unary("SubmitScenario", req, timeout))

    def validate(self, scenario, timeout: float | None = None) -> list[Violation]:
        """The server's dry-run validation: [Violation(field, rule)], empty if valid."""
        req = service_pb2.ValidateScenarioRequest(scenario=scenario_message(scenario, self.robots))
        resp = self._unary("ValidateScenario", req, timeout)
        return [Violation(v.field, v.description) for v in resp.violations]

    def get(self, run, timeout: float | None = None) -> Record:
        """The run ("runs/ID", "ID" or a run record), with its scenario."""
        return _run(self._unary("GetRun", service_pb2.GetRunRequest(name=_run_name(run)), timeout))

    def list(self, state: str | int | None = None, sweep=None, page_size: int = 100, limit: int | None = None,
             timeout: float | None = None) -> list[Record]:
        """Runs, newest first, every page (or the first `limit`); state:
        "DONE", ... or a Run.State number; sweep: only its samples."""
        if isinstance(state, str):
            state = service_pb2.Run.State.Value(state)
        req = service_pb2.ListRunsRequest(page_size=page_size, state=state or 0,
                                          sweep=_sweep_name(sweep) if sweep else "")
        out: list[Record] = []
        while True:
            resp = self._unary("ListRuns", req, timeout)
            out.extend(_run(r) for r in resp.runs)
            if limit is not None and len(out) >= limit:
                return out[:limit]
            if not resp.next_page_token:
                return out
            req.page_token = resp.next_page_token

    def cancel(self, run, timeout: float | None = None) -> Record:
        """Cancels a queued or running run (FAILED_PRECONDITION if it ended)."""
        return _run(self._unary("CancelRun", service_pb2.CancelRunRequest(name=_run_name(run)), timeout))

    def watch(self, run, max_rate: float | None = None, timeout: float | None = None) -> Iterator[Record]:
        """WatchRun: Records with `kind` "update" (RunUpdate: state, event,
        captured, ...) or "sample" (StateSample: t, q, reaction, phase, ...),
        in the server's order, ending after the run's final update (which
        also carries `stats`, the StreamStats). max_rate [Hz]: samples per
        second (server default 50)."""
        req = service_pb2.WatchRunRequest(name=_run_name(run), max_rate=max_rate or 0.0)
        for m in self._stream("WatchRun", req, timeout):
            kind = m.WhichOneof("payload")
            rec = _record(getattr(m, kind)) if kind else Record()
            rec["kind"] = kind or ""
            if m.HasField("stats"):
                rec["stats"] = _record(m.stats)
            yield rec

    def wait(self, run, timeout: float | None = None) -> Record:
        """Waits for the run's end (WatchRun until its final update), then
        returns GetRun. The samples come at the server's default rate and are
        dropped: WatchRunRequest has no "updates only" option (max_rate 0
        means 50 Hz)."""
        if timeout is not None:
            _timeout(timeout)  # before the first message is awaited
        for _ in self.watch(run, max_rate=None, timeout=timeout):
            pass
        return self.get(run)

    def result_raw(self, run, timeout: float | None = None) -> tuple[bytes, "scenario_pb2.RunSummary"]:
        """GetRunResult as the server sends it: trajectory.csv (bytes,
        byte-identical to capture-sim run's) and the RunSummary message."""
        chunks, summary = [], None
        for m in self._stream("GetRunResult", service_pb2.GetRunResultRequest(name=_run_name(run)), timeout):
            if m.HasField("summary"):
                summary = m.summary
            else:
                chunks.append(m.csv)
        if summary is None:
            raise CaptureError(grpc.StatusCode.DATA_LOSS, "the result stream ended without its summary", "GetRunResult")
        return b"".join(chunks), summary

    def result(self, run, timeout: float | None = None) -> tuple[dict[str, np.ndarray], dict]:
        """(trajectory, summary) of an ended run, as capture.simulate returns
        them: {CSV column: float64 array} and the summary dict (summary.json's
        keys). FAILED_PRECONDITION while the run has not ended."""
        csv, summary = self.result_raw(run, timeout)
        return parse_trajectory_csv(csv), summary_dict(summary)

    # ------------------------------------------------------------ sweeps (campaigns)
    def submit_sweep(self, sweep, request_id: str | None = None, timeout: float | None = None) -> Record:
        """A capture.v1.Sweep (dict, JSON text, or path; its base inline:
        base_file is resolved against the sweep file's folder)."""
        from .v1 import sweep_pb2
        sweep_dir = None
        if isinstance(sweep, dict):
            text = json.dumps(sweep)
        elif isinstance(sweep, (str, os.PathLike)) and not str(sweep).lstrip().startswith("{"):
            with open(sweep, encoding="utf-8") as f:
                text = f.read()
            sweep_dir = os.path.dirname(os.path.abspath(os.fspath(sweep)))
        else:
            text = sweep
        msg = sweep_pb2.Sweep()
        try:
            json_format.Parse(text, msg)
        except json_format.ParseError as e:
            raise InvalidScenario(f"invalid sweep JSON: {e}", [("sweep", str(e))]) from None
        if msg.base_file:
            path = os.path.join(sweep_dir or ".", msg.base_file)
            base = scenario_message(path, self.robots)
            msg.base.CopyFrom(base)
            msg.ClearField("base_file")
        else:
            _resolve_urdf_file(msg.base, sweep_dir, self.robots)
        req = service_pb2.SubmitSweepRequest(sweep=msg, request_id=request_id or "")
        return _sweep(self._unary("SubmitSweep", req, timeout))

    def get_sweep(self, sweep, timeout: float | None = None) -> Record:
        return _sweep(self._unary("GetSweep", service_pb2.GetSweepRequest(name=_sweep_name(sweep)), timeout))

    def watch_sweep(self, sweep, timeout: float | None = None) -> Iterator[Record]:
        """WatchSweep: the SweepRun each time a sample starts or ends; the
        last one has ended, with its statistics."""
        for m in self._stream("WatchSweep", service_pb2.WatchSweepRequest(name=_sweep_name(sweep)), timeout):
            rec = _sweep(m.sweep)
            rec["run"] = m.run
            yield rec


def _run(msg) -> Record:
    r = _record(msg)
    r["id"] = r["name"].split("/", 1)[-1]
    return r


def _sweep(msg) -> Record:
    r = _record(msg)
    r["id"] = r["name"].split("/", 1)[-1]
    return r


def _error(e: grpc.RpcError, call: str) -> CaptureError:
    code = e.code() if hasattr(e, "code") else grpc.StatusCode.UNKNOWN
    message = e.details() if hasattr(e, "details") else str(e)
    message = message or ""
    if code == grpc.StatusCode.INVALID_ARGUMENT:
        v = _violations(message)
        if v:
            return InvalidScenario(message, v, call)
    return CaptureError(code, message, call)
