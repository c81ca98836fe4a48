"""What the report shows besides the claims: the derivation, the plant file's own sets, a
representative closed-loop trajectory and the data of the inner-input-bounds figure."""

import math

import numpy as np
import sympy

from verifiedrmpc.reach.inputs import inner_input_lists
from verifiedrmpc.reach.model import set_box
from verifiedrmpc.symbolic import compare_printed
from verifiedrmpc.symbolic.summary import derivation_json

__all__ = ["derivation_section", "given_sets", "regions_section", "region_slices", "region_volume",
           "trajectory_section", "input_bounds_section", "units_section"]

#: The box of the paper's Fig. 2 (Example 1): X_{k+j|k} = [-pi/4, 0] x [-0.9666, -0.6283].
PAPER_FIG2_BOX = ([-math.pi / 4, -0.9666], [0.0, -0.6283])


def derivation_section(plant, lin):
    return derivation_json(plant, lin, compare_printed(plant, lin))


def _decimal(e):
    """A number of the plant file for display (4 significant digits; the exact value is kept)."""
    try:
        return f"{float(e):.4g}"
    except (TypeError, ValueError, OverflowError):
        return sympy.sstr(e)


def given_sets(plant):
    """The plant file's own sets (what a paper prints: Z, X0, W, ...): ``{name: {"exact",
    "decimal"}}``, the exact text and a decimal one for reading."""
    out = {}
    for name, spec in plant.sets.items():
        if hasattr(spec, "lower"):
            pairs = list(zip(spec.lower, spec.upper))
            out[name] = {"exact": " × ".join(f"[{sympy.sstr(a)}, {sympy.sstr(b)}]" for a, b in pairs),
                         "decimal": " × ".join(f"[{_decimal(a)}, {_decimal(b)}]" for a, b in pairs)}
        else:
            text = f"H-polytope with {len(spec.b)} rows"
            out[name] = {"exact": text, "decimal": text}
    if plant.w_auto:
        out["W"] = {"exact": '"auto" (W_sound)', "decimal": '"auto" (W_sound)'}
    return out


def _power_of_time(unit, k):
    if k == 0:
        return unit
    return f"{unit}/s" if k == 1 else f"{unit}/s^{k}"


def units_section(plant, lin):
    """Unit names for the report's axes: ``states``, ``inputs`` (the plant file's ``[units]``),
    ``z`` and ``v``: the Brunovsky coordinates are the outputs and their time derivatives, so
    ``z`` of output i at depth k has the output's unit per s^k and ``v_i`` per s^{r_i}.  An
    output's unit is the file's ``outputs`` entry, else that of the state it equals.  Empty
    strings where nothing is known."""
    units = plant.units or {}
    states = list(units.get("states", [""] * plant.n))
    inputs = list(units.get("inputs", [""] * plant.m))
    outputs = list(units.get("outputs", [""] * plant.m))
    for i, h in enumerate(plant.h):
        if not outputs[i] and h in plant.states:
            outputs[i] = states[list(plant.states).index(h)]
    z, v = [], []
    for out, r in zip(outputs, lin.relative_degree):
        z += [_power_of_time(out, k) if out else "" for k in range(r)]
        v.append(_power_of_time(out, r) if out else "")
    return {"states": states, "inputs": inputs, "outputs": outputs, "z": z, "v": v}


#: points per axis of a slice's grid, merged from three uniform parts: over X's extent, over the
#: region's box hull X0_hull (widened) and over the slice's own extent (found by a first pass on
#: the first two, widened by one of their cells); a part's points inside a finer part's range are
#: dropped, so the spacing changes only at a part's ends
SLICE_COARSE = 21
SLICE_HULL = 25
SLICE_FINE = 45
#: the hull's part covers X0_hull widened by this factor (the region's edge shows)
SLICE_MARGIN = 1.15
#: the codes of a slice's rows (``regions.slices[i].certified``)
SLICE_CODES = {"0": "not certified", "1": "certified", "2": "undecided"}
#: Monte Carlo samples (uniform over X0_hull) of the region's volume, and their seed
VOLUME_SAMPLES = 4000
VOLUME_SEED = 0
#: the normal quantile of the 95 % (Wilson) interval of the volume's fraction
Z95 = 1.959963984540054


def _slice_axis(parts):
    """The grid of one axis of a slice from ``parts`` = ``[(lo, hi, count)]``, the widest (X's
    extent) first: each part uniform, its points inside a later (finer) part's range dropped; the
    operating point's 0 is a grid point when X's extent holds it."""
    pts = []
    for k, (lo, hi, count) in enumerate(parts):
        p = np.linspace(lo, hi, count) if lo < hi else np.array([lo])
        for flo, fhi, _ in parts[k + 1:]:
            p = p[(p < flo) | (p > fhi)]
        pts.append(p)
    lo, hi = parts[0][0], parts[0][1]
    if lo <= 0.0 <= hi:
        pts.append(np.array([0.0]))
    return [float(v) for v in np.unique(np.concatenate(pts))]


def _extent(values, codes, axis):
    """The range of ``values`` where some point is certified or undecided (``codes != "0"`` along
    ``axis``), widened by one grid step each side; None when there is none."""
    idx = np.flatnonzero((codes != "0").any(axis=axis))
    if not len(idx):
        return None
    return values[max(idx[0] - 1, 0)], values[min(idx[-1] + 1, len(values) - 1)]


def _slice_pairs(n):
    """The pairs of states the report draws: x1–x2 (and x3–x4 when n >= 4)."""
    return [p for p in ((0, 1), (2, 3)) if max(p) < n] if n >= 2 else []


def region_slices(plant, design, pairs=None):
    """2-D slices of the certified region 𝒳0 = {x ∈ X : T(x) ∈ Z0} through the operating point
    (the other coordinates 0): for each pair ``(a, b)`` a grid over X's extent, finer over the
    region's box hull and finest over the slice itself (:data:`SLICE_COARSE`, :func:`_slice_axis`),
    each point classified by the rigorous membership test
    (:func:`verifiedrmpc.rmpc.region.membership`; a point of both passes is tested once).
    ``certified[i][j]`` is the code of the point ``(x[j], y[i])`` (:data:`SLICE_CODES`)."""
    from verifiedrmpc.rmpc.region import membership
    Z0 = design.sets.get("Z0")
    if Z0 is None:
        return None
    X = design.sets["X"]
    hull = design.sets.get("X0_hull")
    n = design.model.n
    X_spec = plant.sets["X"]
    code = {"not certified": "0", "certified": "1", "undecided": "2"}
    known = {}

    def grid(a, b, xs, ys):
        rows = []
        point = [0.0] * n
        for yv in ys:
            row = []
            for xv in xs:
                if (xv, yv) not in known:
                    point[a], point[b] = xv, yv
                    known[xv, yv] = code[membership(design.model, Z0.A, Z0.b, X_spec, point)[0]]
                row.append(known[xv, yv])
            rows.append("".join(row))
        return rows

    out = []
    for a, b in (_slice_pairs(n) if pairs is None else pairs):
        known.clear()
        parts = []
        for i in (a, b):
            lo, hi = float(X.lower[i]), float(X.upper[i])
            part = [(lo, hi, SLICE_COARSE)]
            if hull is not None:
                c = 0.5 * (float(hull.lower[i]) + float(hull.upper[i]))
                r = 0.5 * SLICE_MARGIN * (float(hull.upper[i]) - float(hull.lower[i]))
                part.append((max(lo, c - r), min(hi, c + r), SLICE_HULL))
            parts.append(part)
        xs, ys = (_slice_axis(p) for p in parts)
        rows = grid(a, b, xs, ys)                              # the first pass: where the slice lies
        codes = np.array([list(r) for r in rows])
        ex, ey = _extent(np.asarray(xs), codes, 0), _extent(np.asarray(ys), codes, 1)
        if ex is not None and ey is not None:
            xs = _slice_axis(parts[0] + [(ex[0], ex[1], SLICE_FINE)])
            ys = _slice_axis(parts[1] + [(ey[0], ey[1], SLICE_FINE)])
            rows = grid(a, b, xs, ys)
        out.append({"pair": [a, b], "through": [0.0] * n, "x": xs, "y": ys, "certified": rows})
    return out


def _wilson(k, N, z=Z95):
    """The Wilson score interval of a binomial fraction ``k / N``."""
    if N == 0:
        return 0.0, 1.0
    p = k / N
    den = 1.0 + z * z / N
    mid = (p + z * z / (2 * N)) / den
    half = z * math.sqrt(p * (1 - p) / N + z * z / (4 * N * N)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def _box_volume(lo, hi):
    return float(np.prod(np.asarray(hi, dtype=float) - np.asarray(lo, dtype=float)))


def region_volume(plant, design, samples=VOLUME_SAMPLES, seed=VOLUME_SEED):
    """The volume of 𝒳0 by Monte Carlo: uniform samples of X0_hull (a box containing the region),
    each classified by the rigorous membership test; an undecided sample counts as outside.
    ``{"estimate", "interval" (95 %, Wilson), "samples", "certified", "undecided", "seed",
    "hull_volume"}``, or None without a region."""
    from verifiedrmpc.rmpc.region import membership
    Z0, hull = design.sets.get("Z0"), design.sets.get("X0_hull")
    if Z0 is None or hull is None:
        return None
    lo, hi = np.asarray(hull.lower, dtype=float), np.asarray(hull.upper, dtype=float)
    rng = np.random.default_rng(seed)
    pts = lo + (hi - lo) * rng.random((samples, len(lo)))
    X_spec = plant.sets["X"]
    got = [membership(design.model, Z0.A, Z0.b, X_spec, list(x))[0] for x in pts]
    k, u = got.count("certified"), got.count("undecided")
    vh = _box_volume(lo, hi)
    p_lo, p_hi = _wilson(k, samples)
    return {"estimate": vh * k / samples, "interval": [vh * p_lo, vh * p_hi], "samples": samples, "certified": k,
            "undecided": u, "seed": seed, "hull_volume": vh}


def regions_section(plant, design, samples=VOLUME_SAMPLES, seed=VOLUME_SEED):
    """The regions for the report's figure: X, the hull of Ω = T⁻¹(Z), the certified X0 and the
    paper's printed X0 (``[printed] X0`` of the plant file), as float boxes; and Z (z-space).

    With a start region Z0 (tube scheme) also the region 𝒳0 = {x ∈ X : T(x) ∈ Z0}: ``slices``
    (:func:`region_slices`, codes in ``slice_codes``), ``region_volume`` (:func:`region_volume`:
    ``estimate``, 95 % ``interval``, the sample counts) and, when the plant file prints an X0,
    ``region_g = (vol(𝒳0) / vol(printed X0))^(1/n)`` with ``region_g_interval`` (from the volume's
    interval) and ``X0_g``, the same ratio of the largest box X0 (the geometric mean of its
    half-width ratios)."""
    from verifiedrmpc.reach.model import set_box

    def box(b):
        return None if b is None else {"lower": [float(v) for v in b.lower], "upper": [float(v) for v in b.upper]}
    s = design.sets
    printed = plant.printed.get("X0")
    out = {"X": box(s.get("X")), "Omega": box(s.get("Omega")), "X0": box(s.get("X0")), "Z": box(s.get("Z")),
           "printed_X0": None, "states": list(plant.state_names)}
    if printed is not None:
        lo, hi = set_box(printed, "printed.X0")
        out["printed_X0"] = {"lower": lo, "upper": hi, "source": plant.printed_source}
    if s.get("Z0") is None or s.get("X") is None:
        return out
    out["X0_hull"] = box(s.get("X0_hull"))
    out["slices"] = region_slices(plant, design)
    out["slice_codes"] = dict(SLICE_CODES)
    vol = region_volume(plant, design, samples=samples, seed=seed)
    out["region_volume"] = vol
    if printed is not None and vol is not None:
        n = len(out["printed_X0"]["lower"])
        vp = _box_volume(out["printed_X0"]["lower"], out["printed_X0"]["upper"])

        def g(v):
            return float((v / vp) ** (1.0 / n)) if vp > 0 and v >= 0 else None
        out["region_g"] = g(vol["estimate"])
        out["region_g_interval"] = [g(vol["interval"][0]), g(vol["interval"][1])]
        if out["X0"] is not None:
            out["X0_g"] = g(_box_volume(out["X0"]["lower"], out["X0"]["upper"]))
    return out


def trajectory_section(design, steps, seed, noise="adversarial"):
    """One closed-loop run for the figures (paper Figs. 1, 3, 4)."""
    from verifiedrmpc.rmpc import Controller
    from verifiedrmpc.sim import run_closed_loop
    rec = run_closed_loop(design, Controller(design), steps, noise, seed)
    model = design.model
    z = []
    for x in rec["x"]:
        lo, hi = model.T.natural(list(x), list(x))
        z.append([0.5 * (a + b) for a, b in zip(lo, hi)])
    count = len([u for u in rec["u"] if u is not None])
    chains = []
    for k in sorted({0, min(5, count - 1), min(15, count - 1)}):
        if 0 <= k < len(rec["reach"]) and rec["reach"][k]:
            boxes = rec["reach"][k]
            chains.append({"k": k, "lower": [list(b[0]) for b in boxes], "upper": [list(b[1]) for b in boxes]})
    Vg = design.sets["V_inner_global"]
    return {"t": [float(t) for t in rec["t"][:count]], "x": [list(map(float, x)) for x in rec["x"][:count + 1]],
            "z": z[:count + 1], "z_hat": [list(map(float, zz)) for zz in rec["z_hat"][:count]],
            "v": [list(map(float, v)) for v in rec["v"][:count]], "u": [list(map(float, u)) for u in rec["u"][:count]],
            "V_lower": [list(map(float, V[0][0])) for V in rec["V"][:count]],
            "V_upper": [list(map(float, V[0][1])) for V in rec["V"][:count]],
            "V_global": None if Vg is None else [list(map(float, Vg.lower)), list(map(float, Vg.upper))],
            "U": [list(model.U_lo_inner), list(model.U_hi_inner)], "chains": chains,
            "states": list(design.plant.state_names), "inputs": list(design.plant.input_names), "noise": noise,
            "seed": seed}


def input_bounds_section(design, trajectory=None, samples=240, seed=0):
    """SISO: V(x) at sampled x of a box S, the local inner box V̲(S) and V_inner_global."""
    model, plant = design.model, design.plant
    if model.m != 1:
        return None
    if plant.name == "example2d":
        S = PAPER_FIG2_BOX
    elif trajectory and trajectory["chains"] and len(trajectory["chains"][0]["lower"]) > 3:
        S = (trajectory["chains"][0]["lower"][3], trajectory["chains"][0]["upper"][3])
    else:
        X = set_box(plant.sets["X"], "X")
        S = ([0.25 * a for a in X[0]], [0.25 * b for b in X[1]])
    rng = np.random.default_rng(seed)
    at_min, at_max = model.siso_input_bounds()
    lo_s, hi_s = [], []
    for _ in range(samples):
        x = [a + (b - a) * r for a, b, r in zip(S[0], S[1], rng.random(len(S[0])))]
        a = at_min.natural(x, x)
        b = at_max.natural(x, x)
        l, h = sorted([0.5 * (a[0][0] + a[1][0]), 0.5 * (b[0][0] + b[1][0])])
        lo_s.append(l)
        hi_s.append(h)
    try:
        local = inner_input_lists(model, list(S[0]), list(S[1]))
    except Exception:  # noqa: BLE001 - R not verified on S: no local box to draw
        local = None
    Vg = design.sets.get("V_inner_global")
    if Vg is None:
        X = set_box(plant.sets["X"], "X")
        try:
            g = inner_input_lists(model, *X, budget=256)
        except Exception:  # noqa: BLE001
            g = None
        glob = None if g is None else [g[0][0], g[1][0]]
    else:
        glob = [float(Vg.lower[0]), float(Vg.upper[0])]
    return {"box": [list(S[0]), list(S[1])], "box_text": " × ".join(f"[{a:.4g}, {b:.4g}]" for a, b in zip(*S)),
            "samples_lower": lo_s, "samples_upper": hi_s,
            "local": None if local is None else [local[0][0], local[1][0]], "global": glob}
