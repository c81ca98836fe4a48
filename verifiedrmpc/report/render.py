"""Render a certificate (the dict of :func:`proofs_checks.certify`) into the HTML report."""

from importlib import resources

import jinja2
import numpy as np

from . import figures

__all__ = ["render_report", "CAMPAIGN_KEYS", "witness_rows", "verdict_banner", "region_text", "regions_heading",
           "provenance_rows", "RECHECK"]

CAMPAIGN_KEYS = ("runs", "steps", "strategies", "qp_solves", "infeasible", "fallbacks", "state_violations",
                 "input_violations", "lemma3_violations", "nesting_violations", "recursive_feasibility_violations",
                 "stability_violations")


def num(value, spec=".4g"):
    """Format a number of the certificate; non-finite values were written as None or strings."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return format(value, spec)
    return "—" if value is None else str(value)


def _env():
    loader = jinja2.FunctionLoader(lambda name: (resources.files("verifiedrmpc.report") / "templates" / name)
                                   .read_text(encoding="utf-8"))
    env = jinja2.Environment(loader=loader, autoescape=True, undefined=jinja2.ChainableUndefined)
    env.filters["num"] = num
    return env


def _box_text(s):
    if s is None:
        return "—"
    if "lower" in s:
        return " × ".join(f"[{a:.4g}, {b:.4g}]" for a, b in zip(s["lower"], s["upper"]))
    if "center" in s:
        return f"zonotope, {len(s['generators'][0]) if s['generators'] else 0} generators"
    return f"H-polytope, {len(s['b'])} rows"


#: How to re-check a claim's witness, one line per claim (the certificate's JSON has every number
#: at full precision).
RECHECK = {
    "z_sound": "solve T(x) = z at the point z with any interval Newton or Krawczyk method: the enclosure "
               "x_lower … x_upper of the preimage lies outside X by the violation shown",
    "x0_sound": "evaluate T at the point x with interval arithmetic: the enclosure z_lower … z_upper lies outside Z",
    "w_sound": "integrate x' = f(x) + G(x) u over one period from the point with a validated integrator and form "
               "w = T(x(τ)) − A T(x̂) − B v in the coordinate shown: its enclosure w_lower … w_upper leaves W",
    "intersample": "integrate x' = f(x) + G(x) u from x with the input u with a validated integrator: over the time "
                   "interval shown the state encloses to state_lower … state_upper, outside X in that coordinate",
    "fl_derivation": "substitute the points into the expressions named, with exact rationals",
}
RECHECK_DEFAULT = ("the numbers are floats and the enclosures outward-rounded: re-evaluate at the point with any "
                   "interval or 200-bit arithmetic")


def _compact(value, depth=0):
    """A witness value as short text: numbers to 6 significant digits, points as ``(x1 = …)``."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, (int, float)):
        return format(value, ".6g")
    if isinstance(value, dict):
        return "(" + ", ".join(f"{k} = {_compact(v, depth + 1)}" for k, v in value.items()) + ")"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_compact(v, depth + 1) for v in value) + "]"
    return str(value)


def witness_rows(witness):
    """A claim's witness as ``(field, short text, full JSON text)`` rows for the report's table."""
    import json
    if not isinstance(witness, dict):
        return [("witness", _compact(witness), json.dumps(witness))]
    return [(str(k), _compact(v), json.dumps(v)) for k, v in witness.items()]


def verdict_banner(cert):
    """``(word, rest)``: the verdict word once, and the verdict text without it."""
    word, text = cert["verdict"], cert.get("verdict_text", "")
    rest = text[len(word):].lstrip(" :—-") if text.lower().startswith(word.lower()) else text
    return word.capitalize(), rest


def regions_heading(regions, certified=True):
    """The regions figure's heading: the region 𝒳0 with a start region (slices), else the box X0;
    the paper's printed X0 named only when the plant file gives one."""
    paper = " and the paper's printed X0" if regions.get("printed_X0") else ""
    if regions.get("slices"):
        what = "Certified region 𝒳0" if certified else "Start region 𝒳0 (not certified)"
        return (f"{what} = {{x ∈ X : T(x) ∈ Z0}} (slices through the operating point), the largest box X0 "
                f"inside it and Ω = T⁻¹(Z) against X{paper}")
    return f"Certified region: X0 and Ω = T⁻¹(Z) against X{paper}"


def _g_text(g, interval):
    text = num(g, ".3g")
    if interval and all(isinstance(v, (int, float)) for v in interval):
        text += f" (95 % {num(interval[0], '.3g')}–{num(interval[1], '.3g')})"
    return text


def region_text(cert):
    """The start region's line of the verdict banner (``""`` without a region): its size as ``g``
    against the paper's printed X0 when the plant file gives one (``g = (vol(𝒳0)/vol(printed
    X0))^(1/n)``, vol(𝒳0) by Monte Carlo with the rigorous membership test), else its volume; an
    estimate, said so (the region is certified, its volume is not)."""
    r = cert.get("regions") or {}
    vol = r.get("region_volume")
    if not vol or not r.get("X"):
        return ""
    what = "certified region 𝒳0" if cert.get("verdict") == "certified" else "start region 𝒳0 (not certified)"
    how = (f"vol(𝒳0) by Monte Carlo, {vol.get('samples')} samples of its box hull, each by the rigorous "
           "membership test")
    if r.get("region_g") is not None:
        n = len(r["X"]["lower"])
        text = (f"{what}: g = {_g_text(r['region_g'], r.get('region_g_interval'))} of the paper's printed X0 "
                f"(g = (vol(𝒳0) / vol(printed X0))^(1/{n}); {how})")
        if r.get("X0_g") is not None:
            text += f"; the largest box X0 inside it: g = {num(r['X0_g'], '.3g')}"
        return text
    text = f"{what}: volume {_g_text(vol.get('estimate'), vol.get('interval'))} ({how})"
    box = r.get("X0")
    if box and isinstance(vol.get("estimate"), (int, float)) and vol["estimate"] > 0:
        share = float(np.prod(np.subtract(box["upper"], box["lower"]))) / vol["estimate"]
        text += f"; the largest box X0 inside it: {num(100 * share, '.2g')} % of it"
    return text


def provenance_rows(prov):
    """The provenance as ``(key, text)`` rows (library versions and the command on one line each)."""
    rows = []
    for k, v in prov.items():
        if isinstance(v, dict):
            v = ", ".join(f"{a} {b}" for a, b in v.items())
        elif isinstance(v, list):
            v = " ".join(str(a) for a in v)
        rows.append((k, "—" if v is None else str(v)))
    return rows


def _given(value):
    if isinstance(value, dict):
        return value
    return {"exact": value, "decimal": value}


def _set_rows(cert):
    sets = cert["sets"]
    checks = {c["id"]: c for c in cert["claims"]}
    given = cert.get("given_sets", {})
    rows = []
    spec = [("X", None), ("U", None), ("E", "e_contains_origin"), ("Z", "z_sound"), ("X0", "x0_sound"),
            ("W", "w_sound"), ("W_sound", None), ("E_tilde_max", "e_tilde_sound"), ("V_inner_global", "v_inner_sound"),
            ("S", "tube_invariant"), ("C_p", "cp_invariant"), ("P_f", "pf_nonempty"),
            ("intersample_tube", "intersample")]
    for name, claim_id in spec:
        if sets.get(name) is None and name in ("S", "C_p"):
            continue                                    # the other scheme's set
        c = checks.get(claim_id) if claim_id else None
        rows.append({"name": name, "given": _given(given.get(name, "—")), "used": _box_text(sets.get(name)),
                     "status": c["status"] if c else "", "check": f"{c['status']}" if c else ""})
    return rows


def _unique_ids(figs):
    """Prefix the element ids of each inline SVG (glyphs, clip paths) so that ids are unique in
    the page."""
    out = []
    for i, (title, svg) in enumerate(figs):
        svg = svg.replace('id="', f'id="f{i}-').replace('href="#', f'href="#f{i}-').replace("url(#", f"url(#f{i}-")
        out.append((title, svg))
    return out


def _figures(cert):
    out = []
    units = cert.get("units")
    regions = cert.get("regions")
    if regions and regions.get("X"):
        out.append((regions_heading(regions, cert.get("verdict") == "certified"),
                    figures.fig_regions(regions, units=units)))
    traj = cert.get("trajectory")
    if traj:
        out.append(("Reach sets along a trajectory (paper Fig. 1)", figures.fig_reach_sets(traj, units=units)))
    if cert.get("input_bounds"):
        out.append(("Local and global inner input bounds (paper Fig. 2)",
                    figures.fig_input_bounds(cert["input_bounds"], units=units)))
    if traj:
        out.append(("States and their estimates (paper Fig. 3)", figures.fig_states(traj, units=units)))
        out.append(("Inputs v and u with their bounds (paper Fig. 4)", figures.fig_inputs(traj, units=units)))
    campaign = cert.get("campaign")
    if campaign and campaign.get("summaries"):
        title = ("Campaign: fallbacks and entry into the terminal set" if campaign.get("fallbacks") else
                 "Campaign: entry into the terminal set (no fallback occurred in any run)")
        out.append((title, figures.fig_campaign(campaign)))
    return _unique_ids(out)


def render_report(cert):
    """The report's HTML text (self-contained)."""
    deriv = cert.get("derivation", {})
    derived_rows = []
    for key, label in (("T", "T(x)"), ("b", "b(x) (the paper's α)"), ("R", "R(x) (the paper's β)"),
                       ("u", "u(x, v) = R⁻¹(v − b)"), ("T_inv", "T⁻¹(z)"), ("A", "A = e^{A_c τ}"), ("B", "B")):
        if deriv.get(key) is not None:
            derived_rows.append((label, deriv[key]))
    n = len(cert["sets"]["X"]["lower"])
    ws = cert["sets"].get("W_sound")
    w = cert["sets"].get("W")
    w_upper = lambda s: (s.get("upper") or list(np.asarray(s.get("b", [])[:n]))) if s else [float("nan")] * n  # noqa: E731
    timing = cert.get("timing", {})
    timing_rows = [(k, v) for k, v in timing.items() if isinstance(v, (int, float))]
    timing_rows += [(f"design: {k}", v) for k, v in (timing.get("design_stages") or {}).items() if isinstance(v, (int, float))]
    z_units = list((cert.get("units") or {}).get("z") or [])
    z_heads = [figures.labelled(f"z{i + 1}", z_units[i] if i < len(z_units) else "") for i in range(n)]
    witnesses = {c["id"]: {"rows": witness_rows(c["witness"]), "recheck": RECHECK.get(c["id"], RECHECK_DEFAULT)}
                 for c in cert["claims"] if c.get("witness")}
    return _env().get_template("report.html.j2").render(
        cert=cert, deriv=deriv, derived_rows=derived_rows, set_rows=_set_rows(cert), n=n, z_heads=z_heads,
        witnesses=witnesses, banner=verdict_banner(cert), region_line=region_text(cert),
        provenance_rows=provenance_rows(cert.get("provenance", {})),
        w_sound=w_upper(ws), w_used=w_upper(w), figures=_figures(cert),
        campaign_keys=[k for k in CAMPAIGN_KEYS if cert.get("campaign") and k in cert["campaign"]],
        timing_rows=timing_rows, plant_description=cert.get("plant_description", ""))
