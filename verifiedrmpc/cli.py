"""Command line: ``verifiedrmpc plants | derive | simulate | certify | tune``, ``verifiedrmpc --version``.

Exit status: 0 success, 1 certificate refused, 2 bad input or usage, always with one line on
standard error and never a traceback (set ``VERIFIEDRMPC_DEBUG=1`` to see one for internal
errors).  ``verifiedrmpc`` without a command prints the help on standard output and the
one-line error "no command given" on standard error, and exits with 2 (a command is required).

Positions count from 1 everywhere: ``f[2]`` in the output of ``derive`` is the same entry as
``dynamics.f[2]`` in a plant-file error, and the labels of the printed-formula comparison and of
the JSON (``T[4]``, ``R[1,1]``) count the same way.  Vectors (``f``, ``h``, ``T``, ``b``,
``u``, ``x``) have one index, matrices (``G``, ``M``, ``R``) two, ``[row,column]``.
"""

import argparse
import json
import math
import os
import sys
import tempfile
import time

from .errors import VerifiedRMPCError

# The tool's numerics and its symbolic layer are imported inside the commands that use them:
# `verifiedrmpc recheck` must load none of them (the re-checker's independence).
__all__ = ["main", "derivation_report", "write_atomic"]

EXIT_OK, EXIT_REFUSED, EXIT_USAGE, EXIT_INTERNAL = 0, 1, 2, 3


class UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(f"{self.prog}: {message}")


def _version():
    from . import __version__
    return __version__


def _parser():
    p = _Parser(prog="verifiedrmpc", description="Verified robust MPC through feedback linearization.",
                epilog="Exit status: 0 success / certified, 1 certificate refused, 2 bad input or usage (also "
                       "when no command is given), 3 internal error or a failed campaign (no certificate written), "
                       "130 interrupted. Positions in messages and output count from 1.")
    p.add_argument("--version", action="version", version=f"verifiedrmpc {_version()}")
    sub = p.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    sub.add_parser("plants", help="list the embedded plants")
    d = sub.add_parser("derive", help="print the derived feedback linearization of a plant and check it on X + E")
    d.add_argument("plant", help="embedded plant name or path to a TOML plant file")
    d.add_argument("--json", metavar="FILE", help="also write the derivation as JSON")
    s = sub.add_parser("simulate", help="one closed-loop run of the RMPC controller on the true plant")
    s.add_argument("plant", help="embedded plant name or path to a TOML plant file")
    s.add_argument("--steps", type=_positive, default=80, metavar="K", help="control steps (default 80)")
    s.add_argument("--noise", default="adversarial", metavar="S",
                   help="estimation-error strategy: uniform, vertex, bang-bang, bias, adversarial (default)")
    s.add_argument("--seed", type=_seed, default=1, metavar="N", help="random seed, >= 0 (default 1)")
    s.add_argument("--json", metavar="FILE", help="write the trace as JSON")
    c = sub.add_parser("certify", help="certify a plant: rigorous claims, adversarial campaign, JSON certificate "
                                       "and HTML report")
    c.add_argument("plant", nargs="?", default="manipulator",
                   help="embedded plant name or path to a TOML plant file (default: manipulator)")
    c.add_argument("--json", metavar="FILE", help="certificate path (default reports/<plant>.json)")
    c.add_argument("--html", metavar="FILE", help="report path (default reports/<plant>.html)")
    c.add_argument("--runs", type=_positive, default=100, metavar="R", help="campaign runs (default 100)")
    c.add_argument("--steps", type=_positive, default=100, metavar="K", help="steps per run (default 100)")
    c.add_argument("--seed", type=_seed, default=0, metavar="N", help="campaign seed, >= 0 (default 0)")
    c.add_argument("--workers", type=_positive, default=None, metavar="W",
                   help="parallel worker processes (default: all cores)")
    c.add_argument("--scheduler", metavar="ADDRESS", help="run the campaign on this Dask scheduler")
    c.add_argument("--backend", choices=("fast", "mpmath"), default="fast",
                   help="interval backend of the design and the rigorous claims (default fast)")
    c.add_argument("--no-recheck", action="store_true",
                   help="skip the independent re-check of the rigorous claims (Arb balls and exact rationals)")
    r = sub.add_parser("recheck", help="re-check a certificate's rigorous claims independently (Arb balls, exact "
                                       "rationals, its own derivation)")
    r.add_argument("certificate", help="a certificate written by certify --json")
    r.add_argument("--plant", help="the plant file (default: the certificate's embedded plant or its recorded path)")
    v = sub.add_parser("covers", help="is a state a start the certificate covers? (exit 0 certified start, 1 not "
                                      "certified, 2 undecided or bad input)")
    v.add_argument("certificate", help="a certificate written by certify --json")
    v.add_argument("--x", required=True, metavar="V1,...,Vn", help="the state, comma-separated (the plant's units)")
    v.add_argument("--plant", help="the plant file (default: the certificate's embedded plant or its recorded path)")
    t = sub.add_parser("tune", help="search a gain for the largest certified X0 and print a [controller] block")
    t.add_argument("plant", help="embedded plant name or path to a TOML plant file")
    t.add_argument("--candidates", type=_positive, default=32, metavar="C", help="weight candidates (default 32)")
    t.add_argument("--seed", type=_seed, default=0, metavar="N", help="random seed, >= 0 (default 0)")
    t.add_argument("--budget-s", type=_positive, default=None, metavar="S",
                   help="time budget in seconds (the search stops screening; the best gain still gets its design)")
    t.add_argument("--tau", type=_tau_range, default=None, metavar="LO:HI",
                   help="sampling periods the search may use, in s: a range LO:HI (a few values in it and the "
                        "plant's own) or a list 0.05,0.1 (default: the plant's tau)")
    t.add_argument("--N", type=_horizons, default=None, metavar="LIST",
                   help="horizons the search may use: a list 10,20 or a range LO:HI (its ends and middle) "
                        "(default: the plant's N)")
    t.add_argument("--scheme", choices=("paper", "tube", "both"), default="both",
                   help="schemes the search may use (default both, the plant's first)")
    return p


def _tau_range(text):
    import sympy

    from .plant.expressions import number_from_text
    from .rmpc.tune import tau_values
    try:
        if ":" in text:
            lo, hi = (number_from_text(part) for part in text.split(":", 1))
            tau_values(lo, hi)                        # checks the range
            return ("range", lo, hi)
        values = sorted({number_from_text(part) for part in text.split(",")})
    except (ValueError, TypeError, VerifiedRMPCError):
        raise argparse.ArgumentTypeError(f"expected a range LO:HI or a list of positive periods, found {text!r}") \
            from None
    if not values or any(not (isinstance(v, sympy.Rational) and v > 0) for v in values):
        raise argparse.ArgumentTypeError(f"expected positive periods, found {text!r}")
    return ("list", values)


def _horizons(text):
    try:
        if ":" in text:
            lo, hi = (int(part) for part in text.split(":", 1))
            values = sorted({lo, (lo + hi) // 2, hi})
        else:
            values = sorted({int(part) for part in text.split(",")})
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a list of horizons 10,20 or a range LO:HI, found {text!r}") \
            from None
    if not values or values[0] < 1 or (":" in text and lo > hi):
        raise argparse.ArgumentTypeError(f"expected horizons >= 1 (LO <= HI), found {text!r}")
    return values


def _seed(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, found {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, found {value}")
    return value


def _positive(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, found {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, found {value}")
    return value


def _vector_lines(name, v, indent="  "):
    return [f"{indent}{name}[{i + 1}] = {e}" for i, e in enumerate(v)]


def _matrix_lines(name, M, indent="  "):
    return [f"{indent}{name}[{i + 1},{j + 1}] = {M[i, j]}" for i in range(M.rows) for j in range(M.cols)]


_CHECK_TITLES = (
    ("R_nonsingular", "R(x) nonsingular"),
    ("M_regular", "M(x) regular (T injective)"),
    ("T_inv_branch", "T^-1(T(x)) = x"),
    ("equilibrium", "T(0) = 0, f(0) = 0"),
)


def _check_lines(checks):
    box = checks.get("box")
    if box is None:
        head = f"checks (interval arithmetic; no box: {checks.get('box_error', 'unknown')}):"
    else:
        sides = " x ".join(f"[{lo:.6g}, {hi:.6g}]" for lo, hi in zip(box["lower"], box["upper"]))
        head = f"checks on the box {box['sets']} = {sides} (interval arithmetic, outward rounding):"
    lines = [head]
    for key, title in _CHECK_TITLES:
        c = checks[key]
        status = c["status"].upper() if c["status"] == "fail" else c["status"].replace("_", " ")
        lines.append(f"  {title}: {status}: {c['detail']}")
    lines.append("  (informational: derive succeeds whatever these say; the certificate rests on its own checks)")
    return lines


def derivation_report(plant, lin, comparison=(), checks=None):
    """Readable text of the derivation (list of lines), with the printed-formula comparison and,
    when given, the results of :func:`verifiedrmpc.reach.domain.regularity_checks`."""
    lines = [f"plant: {plant.name}", f"  {plant.description}" if plant.description else None,
             f"states: {', '.join(plant.state_names)}   inputs: {', '.join(plant.input_names)}",
             "dynamics: x' = f(x) + G(x) u,  y = h(x)"]
    lines += _vector_lines("f", plant.f) + _matrix_lines("G", plant.G) + _vector_lines("h", plant.h)
    lines += [f"relative degree: {lin.relative_degree} (sum {sum(lin.relative_degree)} = n = {lin.n})",
              "T(x) (z = T(x)):"]
    lines += _vector_lines("T", lin.T)
    lines += ["M(x) = dT/dx:"] + _matrix_lines("M", lin.M)
    lines.append("Hessians d2T_i/dx2 (non-zero entries):")
    for i, H in enumerate(lin.hessians):
        nz = [f"({r + 1},{c + 1}) {H[r, c]}" for r in range(H.rows) for c in range(r, H.cols) if H[r, c] != 0]
        lines.append(f"  T{i + 1}: " + ("; ".join(nz) if nz else "0"))
    lines += ["b(x) (the paper's alpha; y^(rho) = b + R u):"] + _vector_lines("b", lin.b)
    lines += ["R(x) (decoupling matrix, the paper's beta):"] + _matrix_lines("R", lin.R)
    lines += [f"u(x, v) = R(x)^-1 (v - b(x)), v = ({', '.join(map(str, lin.v))}):"] + _vector_lines("u", lin.u)
    if lin.T_inv is not None:
        lines += [f"T^-1(z) (closed form, z = ({', '.join(map(str, lin.z))})):"] + _vector_lines("x", lin.T_inv)
        if lin.T_inv_conditions:
            lines.append("  branch conditions (T^-1(T(x)) = x where they hold):")
            lines += [f"    {c}" for c in lin.T_inv_conditions]
    else:
        lines.append("T^-1: no closed form (enclosed numerically where needed)")
    lines += [f"A = exp(A_c tau), tau = {lin.tau}:"] + ["  " + str(list(map(str, lin.A.row(i)))) for i in range(lin.A.rows)]
    lines += ["B = int_0^tau exp(A_c s) ds B_c:"] + ["  " + str(list(map(str, lin.B.row(i)))) for i in range(lin.B.rows)]
    if comparison:
        lines.append(f"printed formulas ({plant.printed_source or 'plant file [printed]'}) against the derivation:")
        for c in comparison:
            if c["status"] == "agrees":
                lines.append(f"  {c['quantity']}: agrees")
            elif c["status"] == "undecided":
                lines.append(f"  {c['quantity']}: undecided (printed {c['printed']}, derived {c['derived']})")
            else:
                w = c["witness"]
                point = ", ".join(f"{k} = {v}" for k, v in w["point"].items())
                lines.append(f"  {c['quantity']}: DIFFERS, the derivation wins: printed {c['printed']}, "
                             f"derived {c['derived']}, printed - derived = {c['difference']}; "
                             f"at {point}: printed {w['printed_value']}, derived {w['derived_value']}")
    if checks is not None:
        lines += _check_lines(checks)
    return [ln for ln in lines if ln is not None]


def _check_output_path(path):
    """Refuse an output file that cannot be written, before any work is done."""
    target = os.path.abspath(path)
    parent = os.path.dirname(target) or "."
    if os.path.isdir(target):
        raise UsageError(f"cannot write {path}: it is a directory")
    if not os.path.isdir(parent):
        raise UsageError(f"cannot write {path}: no such directory {parent}")
    if os.path.exists(target) and not os.access(target, os.W_OK):
        raise UsageError(f"cannot write {path}: permission denied")
    if not os.path.exists(target) and not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"cannot write {path}: permission denied on {parent}")


def _finite_json(value):
    """``value`` with non-finite floats written as strings (``"inf"``), so the file is valid JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, dict):
        return {k: _finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_json(v) for v in value]
    return value


def write_atomic(path, text):
    """Write ``text`` to ``path`` atomically: a temporary file in the same directory, flushed and
    synced, then renamed over the target (an interrupted run leaves the old file or none)."""
    target = os.path.abspath(path)
    directory = os.path.dirname(target) or "."
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.basename(target), dir=directory)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)           # the permissions a plain open() would give
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
        tmp = None
    except OSError as exc:
        raise UsageError(f"cannot write {path}: {exc.strerror}") from None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


def _write_json(path, data):
    write_atomic(path, json.dumps(_finite_json(data), indent=2, allow_nan=False) + "\n")


def _cmd_plants(args, out):
    from .plant import embedded_plants
    for name, description in embedded_plants():
        print(f"{name}\t{description}", file=out)
    return EXIT_OK


def _cmd_derive(args, out):
    if args.json:
        _check_output_path(args.json)
    from .plant import load_plant
    from .reach.domain import regularity_checks
    from .symbolic import compare_printed, linearize
    plant = load_plant(args.plant)
    reject_undefined_expressions(plant)
    lin = linearize(plant)
    comparison = compare_printed(plant, lin)
    checks = regularity_checks(plant, lin)
    print("\n".join(derivation_report(plant, lin, comparison, checks)), file=out)
    if args.json:
        from .symbolic.summary import derivation_json
        _write_json(args.json, derivation_json(plant, lin, comparison, checks))
    return EXIT_OK


def reject_undefined_expressions(plant):
    """A plant whose f, G or h leaves its real domain somewhere on X ⊕ E is bad input: a
    :class:`PlantError` naming the file, the key and a witness point."""
    from .errors import PlantError
    from .reach.domain import plant_domain_check, region_box
    try:
        box = region_box(plant)
    except VerifiedRMPCError:
        return
    res = plant_domain_check(plant, box)
    if res["status"] == "fail":
        w = res["witness"]
        raise PlantError(plant.source, w["key"], f"{w['expression']} leaves its real domain on X + E {w['where']}")


def _progress_printer():
    """Stage messages on standard error, one line each (errors are the one line starting with
    ``verifiedrmpc: error:``)."""
    def say(text):
        print(f"  {text}", file=sys.stderr, flush=True)
    return say


def _refusal_lines(design):
    lines = [f"design refused: {reason}" for reason in design.reasons]
    if design.margins:
        lines.append("margin table (what each tightening term uses of each row, the slack left, and the slack after "
                     "the terminal tail relative to the row):")
        lines += _margin_lines(design.margins)
    return lines


def _num(value, width, spec):
    """A number of a margin row; non-finite values arrive as None or strings from the JSON form."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return format(value, f"{width}{spec}")
    return format("-" if value is None else str(value), f">{width}s")


def _margin_lines(rows):
    if rows and "S" in rows[0]:                   # the tube scheme's table
        out = [f"  {'row':22s} {'available':>10s} {'h_S':>9s} {'K(S+E)':>9s} {'slack':>9s} {'slack/avail':>12s}"]
        for r in rows:
            out.append(f"  {r['row']:22s} {_num(r['available'], 10, '.4g')} {_num(r['S'], 9, '.3g')} "
                       f"{_num(r['K_S_E_tilde'], 9, '.3g')} {_num(r['slack'], 9, '.3g')} "
                       f"{_num(r['slack_fraction'], 12, '.3g')}")
        return out
    head = (f"  {'row':22s} {'available':>10s} {'E_tilde':>9s} {'sum L W':>9s} {'sum KL W':>9s} {'tail':>9s} "
            f"{'slack':>9s} {'(slack-tail)/avail':>18s}")
    out = [head]
    for r in rows:
        out.append(f"  {r['row']:22s} {_num(r['available'], 10, '.4g')} {_num(r['E_tilde'], 9, '.3g')} "
                   f"{_num(r['sum_L_W_hat'], 9, '.3g')} {_num(r['sum_KL_W_hat'], 9, '.3g')} "
                   f"{_num(r.get('terminal_tail', 0.0), 9, '.3g')} {_num(r['slack'], 9, '.3g')} "
                   f"{_num(r['slack_fraction'], 18, '.3g')}")
    return out


def _cmd_simulate(args, out):
    if args.json:
        _check_output_path(args.json)
    from .plant import load_plant
    from .rmpc import Controller, design
    from .sim import STRATEGIES, run_closed_loop, trace_json
    from .sim import analysis
    if args.noise not in STRATEGIES:
        raise UsageError(f"--noise: expected one of {', '.join(STRATEGIES)}, found {args.noise!r}")
    plant = load_plant(args.plant)
    reject_undefined_expressions(plant)
    d = design(plant, progress=_progress_printer())
    if not d.ok:
        print("\n".join(_refusal_lines(d)), file=out)
        return EXIT_REFUSED
    from tqdm import tqdm
    with tqdm(total=args.steps, desc="simulate", unit="step", file=sys.stderr, disable=None) as bar:
        rec = run_closed_loop(d, Controller(d), args.steps, args.noise, args.seed, progress=lambda k: bar.update(1))
    trace = trace_json(d, rec)
    if args.json:
        _write_json(args.json, trace)
    feas = analysis.recursive_feasibility(rec, d)
    cons = analysis.constraints(rec, d)
    X = d.sets["X"]
    xs = [x for x in rec["x"]] + [p for pts in rec["between"] for p in pts]
    import numpy as np
    margin = float(np.min([np.min(np.minimum(np.asarray(X.upper) - x, x - np.asarray(X.lower))) for x in xs]))
    times = np.asarray(rec["step_time_s"]) * 1e3
    print(f"{plant.name}: {len(rec['u'])} steps ({args.noise} noise, seed {args.seed}); QP infeasible or rejected "
          f"{feas['qp_infeasible_or_rejected']}, fallbacks {feas['fallbacks']}, steps without a verified input "
          f"{feas['violations']}; worst state margin to X {margin:.4g} (violations {cons['violations']}); "
          f"median step {np.median(times):.2f} ms", file=out)
    return EXIT_OK if feas["violations"] == 0 and cons["violations"] == 0 else EXIT_REFUSED


def _claims_table(claims):
    lines = [f"  {'claim':22s} {'kind':10s} {'status':14s} detail"]
    for c in claims:
        detail = " ".join(str(c["detail"]).split())
        if len(detail) > 110:
            detail = detail[:107] + "..."
        lines.append(f"  {c['id']:22s} {c['kind']:10s} {c['status']:14s} {detail}")
    return lines


def _cmd_certify(args, out):
    from .plant import load_plant
    plant = load_plant(args.plant)
    reject_undefined_expressions(plant)
    json_path = args.json or os.path.join("reports", f"{plant.name}.json")
    html_path = args.html or os.path.join("reports", f"{plant.name}.html")
    if os.path.abspath(json_path) == os.path.abspath(html_path):
        raise UsageError(f"--json and --html name the same file {json_path}: the report would overwrite the certificate")
    for path, default in ((json_path, args.json is None), (html_path, args.html is None)):
        if not default:
            _check_output_path(path)           # every given path first: nothing is created on bad input
    for path, default in ((json_path, args.json is None), (html_path, args.html is None)):
        if default:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            _check_output_path(path)
    if args.scheduler:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise UsageError("--scheduler needs the optional Dask extra: pip install 'verifiedrmpc[dask]'") from None
    from proofs_checks import certify
    from .errors import CampaignError
    try:
        cert = certify(plant, runs=args.runs, steps=args.steps, seed=args.seed, workers=args.workers,
                       scheduler=args.scheduler, backend=args.backend, progress=_progress_printer(),
                       argv=["verifiedrmpc"] + list(args.argv))
    except CampaignError as exc:
        print(f"verifiedrmpc: error: the campaign failed, no certificate was written: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INTERNAL
    print(f"plant: {plant.name} ({plant.scheme} scheme, {plant.constraints}-time constraint semantics, backend "
          f"{args.backend})", file=out)
    print("\n".join(_claims_table(cert["claims"])), file=out)
    if cert["design"]["status"] != "ok":
        print("\n".join(f"design refused: {r}" for r in cert["design"]["reasons"]), file=out)
        if cert["design"]["margins"]:
            print("margin table:", file=out)
            print("\n".join(_margin_lines(cert["design"]["margins"])), file=out)
    if not args.no_recheck:
        from proofs_checks.recheck import attach
        t0 = time.perf_counter()
        attach(cert, args.plant)
        cert.setdefault("timing", {})["recheck_s"] = time.perf_counter() - t0
        print(f"re-checked independently: {cert['recheck']['text']}" +
              ("" if cert["recheck"]["complete"] else " — not a complete confirmation"), file=out)
    _write_json(json_path, cert)
    from .report import render_report
    write_atomic(html_path, render_report(cert))
    print(f"verdict: {cert['verdict_text']}", file=out)
    print(f"certificate: {json_path}; report: {html_path}", file=out)
    return EXIT_OK if cert["verdict"] == "certified" else EXIT_REFUSED


def _rigorous_reasons(design):
    """The rigorous claims of the certificate on a design: the ones that did not pass, with why."""
    from proofs_checks import RIGOROUS, Context, run_claims
    ctx = Context(plant=design.plant, lin=design.lin, design=design, model=design.model, backend=design.model.backend)
    return [f"claim {r['id']} {r['status']}: {r['detail']}" for r in run_claims(ctx, RIGOROUS)
            if r["status"] not in ("pass", "not_applicable")]


def _cmd_tune(args, out):
    from .plant import load_plant
    from .rmpc.tune import controller_block, tau_values, tune
    plant = load_plant(args.plant)
    taus = None
    if args.tau is not None:
        taus = tau_values(args.tau[1], args.tau[2], own=plant.tau) if args.tau[0] == "range" else args.tau[1]
    result = tune(plant, candidates=args.candidates, seed=args.seed, progress=_progress_printer(),
                  budget_s=args.budget_s, taus=taus, horizons=args.N,
                  schemes=None if args.scheme == "both" else [args.scheme], confirm=_rigorous_reasons)
    print(controller_block(plant, result), file=out)
    return EXIT_OK if result["status"] == "ok" else EXIT_REFUSED


def _cmd_recheck(args, out):
    from proofs_checks.recheck.__main__ import main as recheck_main
    return recheck_main([args.certificate] + (["--plant", args.plant] if args.plant else []), out=out)


def _cmd_covers(args, out):
    import hashlib
    import json

    from .plant import embedded_plants, load_plant
    from .plant.expressions import number_from_text
    from .rmpc.region import covers
    from .rmpc.serialize import set_from_json
    from .reach import compile_plant
    from .symbolic import linearize
    try:
        with open(args.certificate, encoding="utf-8") as fh:
            cert = json.load(fh)
    except (OSError, ValueError) as exc:
        raise UsageError(f"{args.certificate}: cannot read the certificate: {_one_line(exc)}") from None
    if not isinstance(cert, dict) or not isinstance(cert.get("sets"), dict):
        raise UsageError(f"{args.certificate}: key 'sets': expected an object")
    name = args.plant or (cert.get("plant") if cert.get("plant") in dict(embedded_plants()) else
                          (cert.get("provenance") or {}).get("plant_source"))
    plant = load_plant(name)
    if hashlib.sha256(plant.text.encode("utf-8")).hexdigest() != (cert.get("provenance") or {}).get("plant_sha256"):
        raise UsageError(f"{args.certificate}: key 'provenance.plant_sha256': the plant {name!r} is not the one "
                         "certified (its text's hash differs)")
    try:
        x = [float(number_from_text(t.strip())) for t in args.x.split(",")]
    except (ValueError, TypeError, VerifiedRMPCError):
        raise UsageError(f"--x: expected comma-separated numbers, found {args.x!r}") from None
    if cert.get("verdict") != "certified":
        print(f"not certified: the certificate's verdict is {cert.get('verdict')!r}", file=out)
        return EXIT_REFUSED
    sets = {}
    for key in ("Z0", "X0"):
        try:
            sets[key] = set_from_json(cert["sets"].get(key))
        except (TypeError, ValueError, KeyError, VerifiedRMPCError) as exc:
            raise UsageError(f"{args.certificate}: key 'sets.{key}': {_one_line(exc)}") from None
    model = compile_plant(plant, linearize(plant), backend="fast")
    status, margin, where = covers(model, sets, plant.sets["X"], x)
    region = "the region {x in X : T(x) in Z0}" if sets.get("Z0") is not None else "the box X0"
    if where == "X":
        print(f"{status}: x = {x} lies outside X", file=out)
    else:
        what = f"row {where + 1}" if isinstance(where, int) else "no row decided"
        print(f"{status}: x = {x} against {region}; closest {what}, margin {margin:.6g}", file=out)
    return {"certified start": EXIT_OK, "not certified": EXIT_REFUSED}.get(status, EXIT_USAGE)


COMMANDS = {"plants": _cmd_plants, "derive": _cmd_derive, "simulate": _cmd_simulate, "certify": _cmd_certify,
            "tune": _cmd_tune, "recheck": _cmd_recheck,
            "covers": _cmd_covers}


def main(argv=None, out=None):
    """Run the command line; returns the exit status."""
    out = out or sys.stdout
    try:
        parser = _parser()
        argv = list(sys.argv[1:] if argv is None else argv)
        args = parser.parse_args(argv)
        args.argv = argv
        if args.command is None:
            parser.print_help(out)
            raise UsageError(f"no command given (expected one of {', '.join(COMMANDS)}; see the help above)")
        return COMMANDS[args.command](args, out)
    except UsageError as exc:
        print(f"verifiedrmpc: error: {exc}".replace("verifiedrmpc: error: verifiedrmpc", "verifiedrmpc"), file=sys.stderr)
        return EXIT_USAGE
    except VerifiedRMPCError as exc:
        print(f"verifiedrmpc: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:                 # --help, --version
        return exc.code if isinstance(exc.code, int) else EXIT_OK
    except KeyboardInterrupt:
        print("verifiedrmpc: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # noqa: BLE001 - the one place that turns bugs into one line
        if os.environ.get("VERIFIEDRMPC_DEBUG"):
            raise
        print(f"verifiedrmpc: internal error: {type(exc).__name__}: {_one_line(exc)} "
              "(set VERIFIEDRMPC_DEBUG=1 for a traceback)", file=sys.stderr)
        return EXIT_INTERNAL


def _one_line(exc):
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
