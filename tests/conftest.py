"""Shared fixtures and the hypothesis profiles (:mod:`tests.profiles`: examples stated per test,
scaled under ``VERIFIEDRMPC_HYPOTHESIS=long``)."""

import pytest

from tests import profiles

profiles.load()

VALID_PLANT = '''
name = "test plant"
description = "a valid plant used as a template"
states = ["x1", "x2"]
inputs = ["u"]

[parameters]
a = 0.5
b2 = "2*a"

[dynamics]
f = ["sin(x2)", "-a*x1**2"]
G = [["0"], ["b2"]]
output = ["x1"]

[sets]
X = { lower = ["-pi/2", "-pi/3"], upper = ["pi/2", "pi/3"] }
U = { lower = [-2], upper = [2] }
E = { lower = [-0.01, -0.01], upper = [0.01, 0.01] }
W = "auto"

[controller]
tau = 0.1
N = 5
Q = "identity"
R = "identity"
'''


def _counters():
    from tests.intervals.checks import COUNT
    from tests.sets.test_scale_sweep import EXACT_CHECKS
    return {"intervals": COUNT, "sets": EXACT_CHECKS}


def pytest_sessionfinish(session):
    """Under pytest-xdist, a worker hands its check counts to the controller (summed there)."""
    if hasattr(session.config, "workeroutput"):
        session.config.workeroutput["vr_counts"] = {k: dict(v) for k, v in _counters().items()}


class _WorkerCounts:
    """Registered only with pytest-xdist: sums the workers' counts into the controller's."""

    def pytest_testnodedown(self, node, error):
        got = getattr(node, "workeroutput", {}).get("vr_counts") or {}
        for name, counter in _counters().items():
            for key, value in (got.get(name) or {}).items():
                counter[key] = counter.get(key, 0) + value


def pytest_configure(config):
    if config.pluginmanager.hasplugin("xdist") and not hasattr(config, "workerinput"):
        config.pluginmanager.register(_WorkerCounts(), "vr-worker-counts")


def pytest_terminal_summary(terminalreporter):
    """Report how many enclosure-contains-true-value checks and exact-oracle comparisons of the
    set layer's scale sweeps the run made (here, not in tests/sets/conftest.py: under
    pytest-xdist the controller loads only this conftest)."""
    counts = _counters()
    if counts["sets"]["count"]:
        terminalreporter.write_line(f"set-layer scale sweeps: {counts['sets']['count']} exact rational checks")
    if counts["intervals"]["checks"]:
        terminalreporter.write_line("interval soundness checks (enclosure contains 200-bit value): "
                                    f"{counts['intervals']['checks']}")


_DESIGNS = {}


def design_of(name):
    """The offline design of an embedded plant, computed once per test session."""
    if name not in _DESIGNS:
        import verifiedrmpc as vr
        from verifiedrmpc.rmpc import design
        _DESIGNS[name] = design(vr.load_plant(name))
    return _DESIGNS[name]


@pytest.fixture(params=["compiled", "numpy"])
def code_path(request, monkeypatch):
    """Runs a test twice: on the compiled paths and on the interpreted (NumPy) code."""
    from verifiedrmpc.intervals import kernel
    if request.param == "numpy":
        monkeypatch.setattr(kernel, "ENABLED", False)
    elif not kernel.ENABLED:
        pytest.skip("the compiled paths need Numba (not installed, or VERIFIEDRMPC_KERNEL=0); "
                    "the numpy variant of this test still runs")
    return request.param
