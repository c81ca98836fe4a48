"""The derivation as a JSON-ready dict (expressions as strings), for ``derive --json``, the
certificate and the report."""

__all__ = ["derivation_json"]


def _strings(M):
    return [[str(e) for e in M.row(i)] for i in range(M.rows)]


def derivation_json(plant, lin, comparison=(), checks=None):
    """The derivation as a JSON-ready dict (expressions as strings; labels count from 1)."""
    out = {
        "printed_comparison": list(comparison),
        "plant": plant.name,
        "states": list(plant.state_names),
        "inputs": list(plant.input_names),
        "v": [str(s) for s in lin.v],
        "z": [str(s) for s in lin.z],
        "relative_degree": list(lin.relative_degree),
        "f": [str(e) for e in plant.f],
        "G": _strings(plant.G),
        "h": [str(e) for e in plant.h],
        "T": [str(e) for e in lin.T],
        "M": _strings(lin.M),
        "hessians": [_strings(H) for H in lin.hessians],
        "b": [str(e) for e in lin.b],
        "R": _strings(lin.R),
        "u": [str(e) for e in lin.u],
        "T_inv": None if lin.T_inv is None else [str(e) for e in lin.T_inv],
        "T_inv_conditions": [{"expression": str(c.expression), "kind": c.kind,
                              "lower": None if c.kind == "nonzero" else str(c.lower),
                              "upper": None if c.kind == "nonzero" else str(c.upper), "step": c.step}
                             for c in lin.T_inv_conditions],
        "tau": str(lin.tau),
        "A": _strings(lin.A),
        "B": _strings(lin.B),
        "A_float": [[float(e) for e in lin.A.row(i)] for i in range(lin.A.rows)],
        "B_float": [[float(e) for e in lin.B.row(i)] for i in range(lin.B.rows)],
        "constraints": plant.constraints,
    }
    if checks is not None:
        out["checks"] = checks
    return out
