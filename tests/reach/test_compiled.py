"""The compiled sub-step (reach.compiled) gives the very doubles of the Python step."""

import numpy as np
import pytest

from verifiedrmpc.errors import DomainError, ReachError
from verifiedrmpc.intervals import kernel
from verifiedrmpc.plant import plant_from_text
from verifiedrmpc.reach import compile_plant, compiled, integrate

from .test_integrate import DISTURBED, ESCAPE

pytestmark = pytest.mark.skipif(not kernel.ENABLED, reason="Numba is not available or VERIFIEDRMPC_KERNEL=0")


def _both_ways(model, S, monkeypatch, **kw):
    """step_lists with the compiled sub-step and without it (results or the error's text)."""
    out = []
    for use in (True, False):
        with monkeypatch.context() as m:
            if not use:
                m.setattr(compiled, "programs", lambda model, h: None)
            try:
                out.append(integrate.step_lists(model, *S, **kw))
            except (ReachError, DomainError) as exc:
                out.append(f"{type(exc).__name__}: {exc}")
    return out


@pytest.mark.parametrize("name", ["manipulator", "coupled-oscillators", "example2d"])
def test_compiled_step_equals_the_python_step(name, get_model, monkeypatch):
    """60 boxes per plant (half-widths 1e-3 E .. 30 E), with and without z-form and tubes."""
    model = get_model(name)
    assert compiled.programs(model, model.tau) is not None
    rng = np.random.default_rng(4)
    E = np.array(model.E_hi)
    for k in range(60):
        c = rng.normal(size=model.n) * 10 ** rng.uniform(-2, 0.3)
        w = E * 10 ** rng.uniform(-3, 1.5, size=model.n)
        S = ((c - w).tolist(), (c + w).tolist())
        a, b = _both_ways(model, S, monkeypatch, z_form=k % 3 == 0, want_tube=k % 4 == 0)
        assert repr(a) == repr(b), S


def test_sub_steps_and_failures_agree(monkeypatch):
    """A long period (sub-steps) and a finite escape (no a-priori enclosure) come out the same."""
    model = compile_plant(plant_from_text(ESCAPE))
    for S in (([0.1, 0.1], [0.11, 0.11]), ([0.5, 0.9], [0.6, 1.0])):
        a, b = _both_ways(model, S, monkeypatch)
        assert repr(a) == repr(b)
    assert any(isinstance(r, str) for S in [([0.5, 0.9], [0.6, 1.0])] for r in _both_ways(model, S, monkeypatch))


def test_disturbed_plants_and_the_reference_backend_are_not_compiled(get_model):
    model = compile_plant(plant_from_text(DISTURBED))
    assert compiled.programs(model, model.tau) is None
    reference = get_model("example2d", "mpmath")
    assert compiled.programs(reference, reference.tau) is None
