"""Every number a re-check reads, validated before any claim uses it.

A certificate is untrusted input.  Before a claim is re-checked, this module refuses (exit 2,
naming the key) what cannot be a true certificate's number:

* the JSON itself: a key given twice in one object (Python's ``json`` keeps the last one, so a
  second ``"verdict"`` would silently win), ``NaN``, ``Infinity``, a decimal beyond the double
  range (``1e400`` reads as infinity), an integer beyond 2⁶³ (:func:`loads`);
* a certificate given as a dict (the Python API): any float that is not finite, any integer
  beyond 2⁶³, a bool where a number is meant (:func:`numbers`);
* the ranges the numbers' meanings require (:func:`ranges`): the rounding budgets ``r̄``, ``ρ̄``,
  ``ū`` and the margins ``ε``, ``μ`` are ``>= 0`` (a negative budget is *subtracted* where it
  must be added: with ``r_bar = -1`` a halved Ẽ_max passed the containment check), the period
  ``τ > 0``, the horizon ``N`` a positive integer equal to the vertex plans' length, and the
  matrices and vectors of the dimensions the derivation gives.
"""

import json
import math

__all__ = ["RecheckError", "CertificateError", "loads", "numbers", "ranges", "key_path", "INT_LIMIT"]

#: integers beyond this magnitude are refused: no count, index, seed or horizon comes near it,
#: and a float field written as a huge integer is not a double the tool computed with
INT_LIMIT = 2 ** 63


class RecheckError(ValueError):
    """A malformed certificate or a plant file that does not match it (exit 2)."""


class CertificateError(RecheckError):
    """A certificate number or key that no true certificate can hold (exit 2); ``key`` names it."""

    def __init__(self, key, message):
        super().__init__(f"{key}: {message}")
        self.key = key


class _Bad:
    """A JSON token refused while parsing, kept in place so that its key can be named."""

    def __init__(self, text, why):
        self.text, self.why = text, why


class _Pairs(dict):
    """An object whose pairs repeated a key (the repeated keys in ``duplicates``)."""

    duplicates = ()


def _pairs(pairs):
    out = _Pairs()
    seen = []
    for key, value in pairs:
        if key in out:
            seen.append(key)
        out[key] = value
    if seen:
        out.duplicates = tuple(seen)
        return out
    return dict(out)


def _float(text):
    value = float(text)
    return value if math.isfinite(value) else _Bad(text, "beyond the double range")


def _int(text):
    try:
        value = int(text)
    except ValueError:            # more digits than Python converts (sys.get_int_max_str_digits)
        return _Bad(text[:20] + "…", "an integer with too many digits")
    return value if abs(value) < INT_LIMIT else _Bad(text[:20] + ("…" if len(text) > 20 else ""),
                                                      f"an integer beyond 2^63")


def _constant(text):
    return _Bad(text, "not a finite number (JSON has no NaN or Infinity)")


def loads(text):
    """The certificate parsed strictly; raises :class:`CertificateError` naming the first key that
    is repeated or holds a refused number, ``ValueError`` on text that is not JSON."""
    data = json.loads(text, object_pairs_hook=_pairs, parse_float=_float, parse_int=_int,
                      parse_constant=_constant)
    numbers(data)
    return data


def key_path(path):
    """``controller.tube.rho_bar[0]`` for the path ``('controller', 'tube', 'rho_bar', 0)``."""
    return "".join(f"[{p}]" if isinstance(p, int) else (f".{p}" if i else str(p)) for i, p in enumerate(path)) \
        or "(top level)"


def numbers(data, path=()):
    """Walk ``data``: refuse (:class:`CertificateError`) a repeated key, a non-finite float, an
    integer beyond :data:`INT_LIMIT` or a token :func:`loads` refused, naming where."""
    if isinstance(data, _Bad):
        raise CertificateError(key_path(path), f"{data.text!r} is {data.why}")
    if isinstance(data, dict):
        if getattr(data, "duplicates", ()):
            raise CertificateError(key_path(path + (data.duplicates[0],)), "the key is given twice in one object "
                                   "(a reader would keep only one of them)")
        for key, value in data.items():
            if not isinstance(key, str):
                raise CertificateError(key_path(path), f"a key {key!r} that is not a string")
            numbers(value, path + (key,))
    elif isinstance(data, (list, tuple)):
        for i, value in enumerate(data):
            numbers(value, path + (i,))
    elif isinstance(data, bool) or data is None or isinstance(data, str):
        return
    elif isinstance(data, float):
        if not math.isfinite(data):
            raise CertificateError(key_path(path), f"{data!r} is not a finite number")
    elif isinstance(data, int):
        if abs(data) >= INT_LIMIT:
            raise CertificateError(key_path(path), "an integer beyond 2^63")
    else:
        raise CertificateError(key_path(path), f"a value of type {type(data).__name__}, not a JSON value")


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _vector(ctrl, key, length, where, minimum=None):
    v = ctrl.get(key)
    if not isinstance(v, list) or len(v) != length or not all(_is_number(x) for x in v):
        raise CertificateError(f"{where}.{key}", f"expected a list of {length} numbers, found {str(v)[:60]}")
    if minimum is not None and any(x < minimum for x in v):
        raise CertificateError(f"{where}.{key}", f"a rounding budget must be >= {minimum}, found {min(v)!r}")
    return v


def _matrix(value, rows, cols, key):
    if not isinstance(value, list) or len(value) != rows or \
            not all(isinstance(r, list) and len(r) == cols and all(_is_number(x) for x in r) for r in value):
        raise CertificateError(key, f"expected a {rows} x {cols} matrix of numbers")


def _scalar(ctrl, key, where, positive=False, required=True):
    if key not in ctrl and not required:
        return None
    v = ctrl.get(key)
    if not _is_number(v):
        raise CertificateError(f"{where}.{key}", f"expected a number, found {v!r}")
    if (v <= 0) if positive else (v < 0):
        raise CertificateError(f"{where}.{key}", f"expected a number {'>' if positive else '>='} 0, found {v!r}")
    return v


def ranges(cert, n, m):
    """The ranges and shapes the numbers' meanings require, for a plant of ``n`` states and ``m``
    inputs (raises :class:`CertificateError` naming the key)."""
    seen = set()
    for i, c in enumerate(cert.get("claims") or []):
        cid = c.get("id") if isinstance(c, dict) else None
        if cid in seen:
            raise CertificateError(f"claims[{i}].id", f"the claim {cid!r} is listed twice")
        seen.add(cid)
    ctrl = cert["controller"]
    where = "controller"
    N = ctrl.get("N")
    if not isinstance(N, int) or isinstance(N, bool) or N < 1:
        raise CertificateError("controller.N", f"expected a positive integer, found {N!r}")
    _scalar(ctrl, "tau", where, positive=True)
    for key in ("eps", "mu", "u_rounding"):
        _scalar(ctrl, key, where, required=False)
    _vector(ctrl, "r_bar", n, where, minimum=0)
    for key, shape in (("A", (n, n)), ("B", (n, m)), ("K", (m, n)), ("Q_f", (n, n))):
        if key in ctrl:
            _matrix(ctrl[key], *shape, f"{where}.{key}")
    for key, shape in (("Q", (n, n)), ("R", (m, m))):
        if key in ctrl:
            _matrix(ctrl[key], *shape, f"{where}.{key}")
    tube = ctrl.get("tube")
    if cert["controller"].get("scheme") == "tube":
        if not isinstance(tube, dict):
            raise CertificateError("controller.tube", "the tube scheme's rows and budget are missing")
        _vector(tube, "rho_bar", n, "controller.tube", minimum=0)
        _vector(tube, "hS", 2 * n, "controller.tube")
        _vector(tube, "g_S", 2 * n, "controller.tube")
        _vector(tube, "tV", 2 * m, "controller.tube")
        if tube.get("g_V") is not None:
            _vector(tube, "g_V", 2 * m, "controller.tube")
    steps = N if ctrl.get("scheme") == "tube" else N + 1
    for i, p in enumerate(ctrl.get("vertex_plans") or []):
        key = f"controller.vertex_plans[{i}]"
        vertex, plan = p.get("vertex"), p.get("plan")
        if not isinstance(vertex, list) or len(vertex) != n:
            raise CertificateError(f"{key}.vertex", f"expected {n} numbers")
        if not isinstance(plan, list) or len(plan) != steps:
            raise CertificateError(f"{key}.plan", f"expected {steps} inputs (controller.N = {N} under the "
                                   f"{ctrl.get('scheme')} scheme), found {len(plan) if isinstance(plan, list) else plan!r}")
        _matrix(plan, steps, m, f"{key}.plan")
    boxes = ctrl.get("initial_input_boxes")
    if isinstance(boxes, dict):
        for i, box in enumerate(boxes.get("boxes") or []):
            _matrix(box, 2, m, f"controller.initial_input_boxes.boxes[{i}]")
        if boxes.get("X0_reach") is not None:
            _matrix(boxes["X0_reach"], 2, n, "controller.initial_input_boxes.X0_reach")
        for i, box in enumerate(boxes.get("reach") or []):
            _matrix(box, 2, n, f"controller.initial_input_boxes.reach[{i}]")
    _sets(cert.get("sets") or {}, n, m)


def _dims(n, m):
    """The number of coordinates of each set whose space is fixed (the others: their rows' width)."""
    return {"X": n, "E": n, "D": n, "W": n, "W_sound": n, "Z": n, "X0": n, "E_tilde_max": n, "W_hat_max": n,
            "intersample_tube": n, "S": n, "U": m, "V_inner_global": m}


def _sets(sets, n, m):
    dims = _dims(n, m)
    for name, s in sets.items():
        if s is None:
            continue
        key = f"sets.{name}"
        if not isinstance(s, dict):
            raise CertificateError(key, "expected a set object")
        dim = dims.get(name)
        if dim is None and isinstance(s.get("A"), list) and s["A"] and isinstance(s["A"][0], list):
            dim = len(s["A"][0])
        if dim is None:
            continue
        A, b = s.get("A"), s.get("b")
        if not isinstance(A, list) or not isinstance(b, list) or len(A) != len(b):
            raise CertificateError(key, "expected rows A and offsets b of one length")
        _matrix(A, len(A), dim, f"{key}.A")
        for bound in ("lower", "upper", "center"):
            if bound in s and (not isinstance(s[bound], list) or len(s[bound]) != dim):
                raise CertificateError(f"{key}.{bound}", f"expected {dim} numbers")
        if "lower" in s and "upper" in s and any(lo > hi for lo, hi in zip(s["lower"], s["upper"])):
            raise CertificateError(f"{key}.lower", "a lower bound above its upper bound")
        if "generators" in s:
            G = s["generators"]
            if not isinstance(G, list) or len(G) != dim or not all(isinstance(r, list) for r in G) or \
                    len({len(r) for r in G}) > 1:
                raise CertificateError(f"{key}.generators", f"expected {dim} rows of one length")
