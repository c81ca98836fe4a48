"""One closed-loop run of Algorithm 1 against the true nonlinear plant.

Each step: the strategy picks ``e_k``, the controller gets ``x̂_k = x_k + e_k`` and returns a
verified ``u_k`` (or none), the true plant integrates one period under zero-order hold (with a
bang-bang exogenous disturbance when the plant has one), and the run records everything an
independent check needs: states, estimates, ``ẑ``, ``v``, ``u``, the reach boxes of every step,
the support values and input boxes the controller used, and the states between samples.

A step with no verified input ends the run (it is counted as a recursive-feasibility
violation; nothing unchecked is applied).
"""


import numpy as np

from .noise import NoiseStrategy, disturbance_sequence
from .plant import TruePlant

__all__ = ["simulate", "run_closed_loop", "initial_state", "trace_json"]


#: attempts of the rejection sampling of a point of the start region
REGION_SAMPLES = 2000


def region_state(design, rng):
    """A certified start of the design's region ``𝒳0 = {x ∈ X : T(x) ∈ Z0}`` (seeded): half of the
    time a vertex of Z0 pulled towards 0 by 2⁻¹⁰ and mapped back through T⁻¹ (Newton), else a
    uniform point of X0_hull kept when the rigorous membership test certifies it; None when the
    design has no region or no point was certified."""
    from ..reach.inverse import newton_point
    from ..rmpc.region import membership
    Z0, hull = design.sets.get("Z0"), design.sets.get("X0_hull")
    if Z0 is None or hull is None:
        return None
    X = design.plant.sets["X"]
    lo, hi = np.asarray(hull.lower, dtype=float), np.asarray(hull.upper, dtype=float)
    vertices = getattr(Z0, "exact_vertices", None)
    if vertices and rng.random() < 0.5:
        w = np.array([float(v) for v in vertices[rng.integers(len(vertices))]])
        for pull in (2.0 ** -10, 2.0 ** -6, 2.0 ** -3):
            x = newton_point(design.model, (1.0 - pull) * w, 0.5 * (lo + hi))
            if x is not None and membership(design.model, Z0.A, Z0.b, X, x)[0] == "certified":
                return np.asarray(x, dtype=float)
    for _ in range(REGION_SAMPLES):
        x = lo + (hi - lo) * rng.random(lo.size)
        if membership(design.model, Z0.A, Z0.b, X, x)[0] == "certified":
            return x
    return None


def initial_state(design, rng, kind="corner"):
    """A start: a corner of X0, a point on a face, an interior point, or (``"region"``) a certified
    start of the design's region (:func:`region_state`; an interior point of X0 without one)."""
    if kind == "region":
        x = region_state(design, rng)
        if x is not None:
            return x
        kind = "interior"
    X0 = design.sets["X0"]
    lo, hi = np.asarray(X0.lower, dtype=float), np.asarray(X0.upper, dtype=float)
    n = lo.size
    if kind == "corner":
        return np.where(rng.random(n) < 0.5, lo, hi)
    if kind == "face":
        x = lo + (hi - lo) * rng.random(n)
        i = rng.integers(n)
        x[i] = lo[i] if rng.random() < 0.5 else hi[i]
        return x
    return lo + (hi - lo) * rng.random(n)


def run_closed_loop(design, controller, steps, noise, seed, x0=None, record_supports=True, progress=None):
    """Run ``steps`` steps; returns a dict of NumPy-friendly per-step records (see module doc)."""
    rng = np.random.default_rng(seed)
    model = design.model
    plant = TruePlant(design.plant)
    strategy = NoiseStrategy(noise, model, rng, controller)
    x = initial_state(design, rng) if x0 is None else np.asarray(x0, dtype=float)
    controller.reset()
    rec = {"t": [], "x": [x.copy()], "x_hat": [], "e": [], "z_hat": [], "v": [], "u": [], "feasible": [],
           "fallback": [], "source": [], "step_time_s": [], "qp_time_s": [], "reach": [], "between": [],
           "sim_error": [], "supports": [], "V": [], "events": [], "plan": [], "qp_status": [], "lam": [],
           "z_bar0": []}
    tau = float(design.plant.tau)
    for k in range(steps):
        e = strategy(k, x)
        x_hat = x + e
        u, info = controller.step(x_hat)
        rec["t"].append(k * tau)
        rec["x_hat"].append(x_hat)
        rec["e"].append(x_hat - x)
        rec["z_hat"].append(info.z_hat)
        rec["v"].append(None if info.v is None else np.asarray(info.v, dtype=float))
        rec["u"].append(None if u is None else np.asarray(u, dtype=float))
        rec["feasible"].append(bool(info.feasible))
        rec["fallback"].append(bool(info.fallback))
        rec["source"].append(info.source)
        rec["qp_status"].append(info.qp_status)
        rec["step_time_s"].append(info.step_time_s)
        rec["qp_time_s"].append(info.qp_time_s)
        rec["reach"].append([(list(lo), list(hi)) for lo, hi in info.reach])
        rec["V"].append([(list(lo), list(hi)) for lo, hi in info.V])
        rec["events"].append(list(info.events))
        rec["plan"].append(None if info.plan is None else np.asarray(info.plan))
        rec["lam"].append(info.lam)
        rec["z_bar0"].append(info.z_bar0)
        if record_supports:
            rec["supports"].append(None if info.supports is None else
                                   {key: [None if a is None else np.asarray(a) for a in val]
                                    for key, val in info.supports.items()})
        if u is None:
            break
        d = disturbance_sequence(model, rng)
        period = plant.period(x, u, d)
        rec["between"].append(period.between)
        rec["sim_error"].append(period.error)
        x = period.x
        rec["x"].append(x.copy())
        if progress is not None:
            progress(k + 1)
    rec["completed_steps"] = len(rec["u"]) if rec["u"] and rec["u"][-1] is not None else max(len(rec["u"]) - 1, 0)
    rec["noise"], rec["seed"] = noise, seed
    return rec


def trace_json(design, rec):
    """The simulation trace of the command line (keys ``plant``, ``tau``, ``noise``, ``seed`` and
    per step ``t, x, x_hat, z_hat, v, u, feasible, fallback, step_time_s, reach``)."""
    def lst(a):
        return None if a is None else [float(v) for v in np.ravel(a)]
    steps = len(rec["u"])
    return {
        "plant": design.plant.name, "tau": float(design.plant.tau), "noise": rec["noise"], "seed": rec["seed"],
        "t": [float(t) for t in rec["t"]],
        "x": [lst(x) for x in rec["x"][:steps]],
        "x_hat": [lst(x) for x in rec["x_hat"]],
        "z_hat": [lst(z) for z in rec["z_hat"]],
        "v": [lst(v) for v in rec["v"]],
        "u": [lst(u) for u in rec["u"]],
        "feasible": list(rec["feasible"]),
        "fallback": list(rec["fallback"]),
        "step_time_s": [float(s) for s in rec["step_time_s"]],
        "reach": [{"lower": [list(map(float, b[0])) for b in boxes], "upper": [list(map(float, b[1])) for b in boxes]}
                  for boxes in rec["reach"]],
        "source": list(rec["source"]),
        "scheme": design.controller.get("scheme", "paper"),
        "lam": [None if v is None else float(v) for v in rec["lam"]],
        "z_bar0": [lst(z) for z in rec["z_bar0"]],
        "x_final": lst(rec["x"][-1]),
    }


def simulate(plant, steps=80, noise="adversarial", seed=1, x0=None, design=None, progress=None, solver=None):
    """One closed-loop run (module docstring); returns the trace dict of :func:`trace_json`
    with the raw record under ``"record"``."""
    from ..rmpc import Controller, design as make_design
    d = make_design(plant) if design is None else design
    ctrl = Controller(d, solver=solver)
    rec = run_closed_loop(d, ctrl, steps, noise, seed, x0=x0, progress=progress)
    out = trace_json(d, rec)
    out["record"] = rec
    return out


