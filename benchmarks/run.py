"""Benchmark runner: ``python benchmarks/run.py [--quick] [--json FILE] [--only KEY ...]``.

Prints a table and writes JSON with one object per metric,
``{"value", "unit", "baseline", "ratio", "notes"}``.  Ratios compare against baselines
measured in the same run; absolute times depend on the machine (the README quotes them with the
machine they came from).  The metrics are listed in ``docs/testing.md`` (Benchmarks); the interval and
max-RPI benchmarks live here, the others in ``loop_bench.py`` (reach, online step, design,
envelope, certify), ``qp_bench.py`` (the QP alone) and ``campaign_bench.py`` (campaign
throughput).
"""

import argparse
import json
import os
import platform
import statistics
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import verifiedrmpc as vr  # noqa: E402
from verifiedrmpc.intervals import interval_function  # noqa: E402

ALL_KEYS = [
    "online_step_ms", "online_step_p99_ms", "online_step_ms_N20", "qp_solve_ms", "qp_solve_ms_N20",
    "reach_sets_ms", "reach_step_us", "baseline_cvxpy_rebuild_ms", "speedup_vs_cvxpy_rebuild",
    "interval_speedup_fast_vs_mpmath", "interval_call_us", "interval_call_both_us", "max_rpi_s",
    "offline_design_s", "campaign_steps_per_s", "certify_default_s", "reach_overestimation",
    "e_tilde_overestimation", "w_sound_overestimation", "w_sound_manipulator", "certified_E_max_deg",
    "certified_E_max_deg_tube", "certified_E_max_deg_paper", "certified_x0_g", "certified_x0_g_paper",
    "online_step_ms_tube", "online_step_ms_paper", "recheck_s", "certified_region_g", "certified_region_g_E02",
    "region_over_F",
]


def metric(value, unit, baseline=None, ratio=None, notes=""):
    return {"value": value, "unit": unit, "baseline": baseline, "ratio": ratio, "notes": notes}


def _random_boxes(k, seed=0):
    """k boxes inside X ⊕ E of the manipulator, half-widths log-uniform in [1e-6, 0.1]."""
    rng = np.random.default_rng(seed)
    lo0 = np.array([-0.80, -0.80, -3.16, -3.16])
    hi0 = -lo0
    c = lo0 + (hi0 - lo0) * rng.random((k, 4))
    h = 10.0 ** rng.uniform(-6, -1, size=(k, 4))
    return np.maximum(c - h, lo0), np.minimum(c + h, hi0)


def bench_interval_speedup(quick):
    """Fast batch vs mpmath reference on b, M and the Hessians of the manipulator, same boxes."""
    lin = vr.linearize(vr.load_plant("manipulator"))
    x = lin.states
    functions = [interval_function(lin.b, x), interval_function(lin.M, x)]
    functions += [interval_function(H, x) for H in lin.hessians]
    k = 200 if quick else 1000
    lo, hi = _random_boxes(k)
    for fn in functions:                       # warm-up: compile gradients, caches
        fn.enclose_batch(lo[:2], hi[:2])
        fn.reference_box(list(lo[0]), list(hi[0]))
    t0 = time.perf_counter()
    fast = [fn.enclose_batch(lo, hi) for fn in functions]
    t_fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = [fn.reference_batch(lo, hi) for fn in functions]
    t_ref = time.perf_counter() - t0
    excess_ulps, excess_rel, contained = [], [], True
    for (a, b), (ra, rb) in zip(fast, ref):
        a, b, ra, rb = (np.asarray(v, float).reshape(k, -1) for v in (a, b, ra, rb))
        contained &= bool(np.all(np.maximum(a, ra) <= np.minimum(b, rb)))
        ex = (b - a) - (rb - ra)
        scale = np.spacing(np.maximum(np.abs(a), np.abs(b)))
        excess_ulps.append(np.max(ex / scale))
        excess_rel.append(np.max(np.where(rb > ra, ex / np.maximum(rb - ra, 1e-300), 0.0)))
    ratio = t_ref / t_fast
    notes = (f"{k} boxes x {len(functions)} functions (b, M, 4 Hessians), natural and mean-value forms "
             f"intersected; fast {t_fast * 1e3:.1f} ms, mpmath {t_ref * 1e3:.0f} ms; width excess of fast over "
             f"mpmath: max {max(excess_ulps):.0f} ulps of the bound, max {max(excess_rel):.2e} relative to the "
             f"reference width (the fast backend widens libm values by 2^-48); enclosures overlap: {contained}")
    return metric(ratio, "x", baseline=t_ref, ratio=ratio, notes=notes)


def _interval_call_boxes():
    lo, hi = _random_boxes(64, seed=1)
    return [list(map(float, r)) for r in lo], [list(map(float, r)) for r in hi]


def _per_call_us(f, lo, hi, reps):
    """Median over 10 blocks of the time per call of ``f`` on the 64 boxes in turn."""
    samples = []
    for block in range(10):
        t0 = time.perf_counter()
        for i in range(reps // 10):
            j = i & 63
            f(lo[j], hi[j])
        samples.append((time.perf_counter() - t0) / (reps // 10) * 1e6)
    return statistics.median(samples)


def bench_interval_call(quick):
    """Latency of one fast enclosure of b(x) on one small box (the online controller's call)."""
    lin = vr.linearize(vr.load_plant("manipulator"))
    fn = interval_function(lin.b, lin.states)
    lo, hi = _interval_call_boxes()
    reps = 2000 if quick else 20000
    natural = _per_call_us(fn.natural_box, lo, hi, reps)
    ref = _per_call_us(lambda a, b: fn.reference_box(a, b, form="natural"), lo, hi, max(200, reps // 50))
    notes = (f"natural form on one box, median of 10 blocks; baseline = mpmath reference natural form on "
             f"the same boxes ({ref:.0f} us)")
    return metric(natural, "us", baseline=ref, ratio=ref / natural, notes=notes)


def bench_interval_call_both(quick):
    """Latency of the one-box natural ∩ mean-value enclosure of b(x), on the boxes of interval_call_us.

    ``ratio`` is this time over the natural form's, measured in alternating blocks in the same
    run (goal <= 2.2; codac 2.1.2's natural ∩ centred form over its natural form: 2.15).
    """
    lin = vr.linearize(vr.load_plant("manipulator"))
    fn = interval_function(lin.b, lin.states)
    lo, hi = _interval_call_boxes()
    fn.enclose_box(lo[0], hi[0])               # compile the derivative program
    reps = 2000 if quick else 20000
    both, natural = [], []
    for _ in range(5):                         # alternate, so that both see the same load
        natural.append(_per_call_us(fn.natural_box, lo, hi, reps // 5))
        both.append(_per_call_us(fn.enclose_box, lo, hi, reps // 5))
    b, n = statistics.median(both), statistics.median(natural)
    notes = (f"natural and mean-value forms intersected on one box (fused box/centre pass, "
             f"{fn.derivative_mode}-mode derivative program); natural form {n:.2f} us in the same "
             f"alternating run; ratio = both / natural (goal <= 2.2)")
    return metric(b, "us", baseline=n, ratio=b / n, notes=notes)


def bench_max_rpi(quick):
    """Extended-state (dimension 5) maximal RPI set of the manipulator's size, certified.

    Phi = [[A + BK, 0], [K, 0]] with the exact A, B of the manipulator at tau = 0.1, K the LQR
    gain (Q = I, R = 1), Y a box of the size of Z x V, and D = D_N W with W the paper's 1e-3
    box (N = 10).  Baseline: the same construction without the certificate.
    """
    from verifiedrmpc.rmpc import linear_design
    from verifiedrmpc.sets import Box, Zonotope, max_rpi
    design = linear_design(vr.linearize(vr.load_plant("manipulator")), np.eye(4), np.eye(1), 10)
    Phi = design.Phi
    Y = Box([-0.5, -0.5, -2.5, -2.5, -5], [0.5, 0.5, 2.5, 2.5, 5])
    D = Zonotope(np.zeros(4), 1e-3 * np.eye(4)).linear_map(design.D_N)
    t0 = time.perf_counter()
    C, info = max_rpi(Phi, Y, D)
    total = time.perf_counter() - t0
    t0 = time.perf_counter()
    max_rpi(Phi, Y, D, certify=False)
    construction = time.perf_counter() - t0
    notes = (f"goal < 5 s; {C.n_constraints} facets, determinedness index {info.determinedness_index}, "
             f"certificate {info.certificate.get('status')}; without certificate {construction:.2f} s")
    return metric(total, "s", baseline=construction, ratio=total / construction, notes=notes)


def _groups():
    """(keys, function of quick returning {key: metric}) for every benchmark, in run order."""
    import campaign_bench
    import loop_bench
    import qp_bench

    def one(key, fn):
        return (key,), lambda quick: {key: fn(quick)}

    def qp(quick):                  # the QP alone; its CVXPY baseline is qp_solve_ms's baseline
        out = qp_bench.bench_qp(quick)
        return {"qp_solve_ms": out["qp_solve_ms"], "qp_solve_ms_N20": out["qp_solve_ms_N20"]}

    def online(quick):              # qp_solve_ms comes from the QP benchmark
        out = loop_bench.bench_online(quick)
        out.pop("qp_solve_ms", None)
        return out

    return [
        one("max_rpi_s", bench_max_rpi),
        one("interval_speedup_fast_vs_mpmath", bench_interval_speedup),
        one("interval_call_us", bench_interval_call),
        one("interval_call_both_us", bench_interval_call_both),
        (("online_step_ms", "online_step_p99_ms", "online_step_ms_N20", "online_step_ms_tube", "online_step_ms_paper",
          "reach_sets_ms", "baseline_cvxpy_rebuild_ms", "speedup_vs_cvxpy_rebuild"), online),
        (("qp_solve_ms", "qp_solve_ms_N20"), qp),
        (("reach_step_us", "reach_overestimation", "e_tilde_overestimation", "w_sound_overestimation",
          "w_sound_manipulator"), loop_bench.bench_reach),
        (("offline_design_s",), loop_bench.bench_design),
        one("campaign_steps_per_s", campaign_bench.bench_campaign),
        (("certified_E_max_deg", "certified_E_max_deg_tube", "certified_E_max_deg_paper"), loop_bench.bench_envelope),
        (("certified_x0_g", "certified_x0_g_paper"), loop_bench.bench_region),
        (("certified_region_g", "region_over_F", "certified_region_g_E02"), loop_bench.bench_regions),
        (("certify_default_s", "recheck_s"), loop_bench.bench_certify),
    ]


def run(quick=False, only=None):
    """Every benchmark (or those whose keys meet ``only``), as ``{key: metric}``."""
    results = {}
    for keys, fn in _groups():
        if only and not set(keys) & set(only):
            continue
        t0 = time.perf_counter()
        results.update(fn(quick))
        print(f"[{time.perf_counter() - t0:7.1f} s] {', '.join(keys)}", file=sys.stderr, flush=True)
    results["_machine"] = {"python": platform.python_version(), "machine": platform.machine(),
                           "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                           "quick": quick}
    return results


def table(results):
    lines = [f"{'metric':36s} {'value':>12s} {'unit':5s} {'ratio':>10s}  notes"]
    for key in ALL_KEYS:
        if key not in results:
            continue
        r = results[key]
        if isinstance(r["value"], list):
            value = "[" + ", ".join(f"{v:.3g}" for v in r["value"]) + "]"
            lines.append(f"{key:36s} {value:>12s} {r['unit']}  {r['notes']}")
            continue
        value = "-" if r["value"] is None else f"{r['value']:.4g}"
        ratio = "-" if r["ratio"] is None else f"{r['ratio']:.4g}"
        lines.append(f"{key:36s} {value:>12s} {r['unit']:5s} {ratio:>10s}  {r['notes']}")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer boxes and calls (a smoke run)")
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON")
    parser.add_argument("--only", nargs="+", metavar="KEY", choices=ALL_KEYS,
                        help="run only the benchmarks that measure these keys")
    args = parser.parse_args(argv)
    results = run(quick=args.quick, only=args.only)
    print(table(results))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
