"""capture: the free-floating space-robot capture simulator from Python (docs/python.md).

Core bindings (the C++ core, no server needed)::

    import capture
    model = capture.Model.from_scenario("scenarios/paper_t1_45deg_free_shape_lse.json")
    H = model.mass_matrix(model.initial_state[0])
    traj, summary = capture.simulate("scenarios/paper_t1_45deg_free_shape_lse.json")
    samples, statistics = capture.sweep("scenarios/sweep_heading_speed.json")
    m = capture.load_map("maps/t2")  # a capture-sim map folder: m["x"], m["y"], m["figures"]["LSE"]["capture_time"][ix, iy]

The client of the service (capture.Client) needs python3-grpcio; it is imported on first use, so the core
works without grpc installed.
"""

from ._errors import ScenarioError, Violation
from ._core import Model, simulate, validate
from ._tables import sweep
from ._maps import load_map

# Client stays out of __all__: `from capture import *` must not need grpc.
__all__ = ["Model", "simulate", "validate", "sweep", "load_map", "ScenarioError", "Violation"]


def __getattr__(name):
    # capture.Client (python/capture/client.py): imported lazily, so that the core needs no grpc.
    if name == "Client":
        from .client import Client

        return Client
    raise AttributeError(f"module 'capture' has no attribute {name!r}")
