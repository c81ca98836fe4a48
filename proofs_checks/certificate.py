"""The JSON certificate: verdict, claims, sets, controller, campaign, timing, provenance.

Floats are Python floats (``json`` writes them with ``repr``, so they read back to the same
doubles); sets are written by :func:`verifiedrmpc.rmpc.serialize.set_to_json`.  The shape is
pinned by ``schema.json`` (JSON Schema, draft 2020-12), shipped with the package.
"""

import datetime
import functools
import hashlib
import json
import platform
import sys
from importlib import metadata, resources
from pathlib import Path

from verifiedrmpc.rmpc.serialize import jsonable, set_to_json

__all__ = ["build_certificate", "provenance", "verdict_of", "load_schema", "source_files", "source_sha256", "SET_KEYS",
           "SOURCE_DATA"]

SET_KEYS = ("X", "U", "E", "D", "W", "W_sound", "Z", "X0", "E_tilde_max", "W_hat_max", "V_inner_global",
            "Y", "C_p", "P_f", "intersample_tube", "S", "Z0", "X0_hull")
_PACKAGES = ("numpy", "scipy", "sympy", "mpmath", "highspy", "daqp", "clarabel", "cvxpy", "numba")


#: The package data a certificate depends on beside the ``.py`` files, per package (globs relative
#: to the package's folder): the embedded plants and the certificate's schema (the report's
#: templates shape only the HTML page, not the certificate).
SOURCE_DATA = {"verifiedrmpc": ("plant/embedded/*.toml",), "proofs_checks": ("schema.json",)}


def load_schema():
    return json.loads((resources.files("proofs_checks") / "schema.json").read_text(encoding="utf-8"))


def source_files():
    """The files of the code that makes a certificate, as ``(path, file)`` sorted by ``path``:
    every ``.py`` file of the packages ``verifiedrmpc`` and ``proofs_checks`` and their
    :data:`SOURCE_DATA`; ``path`` is relative to the folder that holds the packages, with ``/``
    separators (``verifiedrmpc/sets/box.py``)."""
    import proofs_checks
    import verifiedrmpc
    out = {}
    for package in (verifiedrmpc, proofs_checks):
        folder = Path(package.__file__).resolve().parent
        files = list(folder.rglob("*.py"))
        for pattern in SOURCE_DATA[package.__name__]:
            files += folder.glob(pattern)
        for f in files:
            if f.is_file():
                out[f"{package.__name__}/{f.relative_to(folder).as_posix()}"] = f
    return sorted(out.items())


@functools.cache
def source_sha256():
    """SHA-256 of the code that made a certificate: of the manifest of lines ``<SHA-256 of the
    file's bytes>  <path>``, one per file of :func:`source_files` in its order (the lines
    ``sha256sum`` prints; see docs/certificate.md for the command that recomputes it)."""
    manifest = "".join(f"{hashlib.sha256(f.read_bytes()).hexdigest()}  {path}\n" for path, f in source_files())
    return hashlib.sha256(manifest.encode("utf-8")).hexdigest()


def _version(name):
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def provenance(plant, backend, seed, argv=None):
    """Versions, the SHA-256 of the package's source (:func:`source_sha256`) and of the plant
    text, backend, seed, command line and date, and whether the compiled (Numba) paths ran."""
    from verifiedrmpc import __version__
    from verifiedrmpc.intervals import kernel
    from verifiedrmpc.rmpc.qp import DEFAULT_QP_SOLVER
    versions = {name: _version(name) for name in _PACKAGES}
    return {"verifiedrmpc": __version__, "source_sha256": source_sha256(), "python": platform.python_version(),
            "versions": versions,
            "compiled": bool(kernel.ENABLED),
            "lp_solver": f"HiGHS (highspy {versions['highspy']})",
            "qp_solver": f"{DEFAULT_QP_SOLVER} {versions.get(DEFAULT_QP_SOLVER)}",
            "plant_source": plant.source, "plant_sha256": hashlib.sha256(plant.text.encode("utf-8")).hexdigest(),
            "backend": backend, "seed": seed, "command": list(sys.argv if argv is None else argv),
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


#: Claims that may be ``not_applicable`` without blocking the verdict, and when.
_NOT_APPLICABLE = {"intersample": ("constraints", "sampled"), "tube_invariant": ("scheme", "paper")}
SCHEME_NAMES = {"paper": "the paper's scheme (Algorithm 1)", "tube": "the tube scheme"}


def verdict_of(claims, semantics, scheme="paper"):
    """``certified`` when every claim passes (``not_applicable`` aside, where the semantics or the
    scheme make a claim moot), else ``refused``; the text names the semantics and the scheme."""
    setting = {"constraints": semantics, "scheme": scheme}

    def accepted(c):
        if c["status"] == "pass":
            return True
        key = _NOT_APPLICABLE.get(c["id"])
        return c["status"] == "not_applicable" and key is not None and setting[key[0]] == key[1]
    blocking = [c["id"] for c in claims if not accepted(c)]
    ok = not blocking
    verdict = "certified" if ok else "refused"
    when = "at all times (between samples too)" if semantics == "continuous" else "at the sampling instants"
    text = (f"certified under {SCHEME_NAMES[scheme]}: every claim holds; constraints hold {when}" if ok else
            f"refused under {SCHEME_NAMES[scheme]}: {', '.join(blocking)} did not pass")
    return verdict, text


def build_certificate(plant, design, claims, campaign, timing, prov):
    """The certificate dict (module docstring)."""
    c = design.controller
    verdict, text = verdict_of(claims, plant.constraints, plant.scheme)
    ctrl = {"A": c["A"], "B": c["B"], "K": c["K"], "Q": c["Q"], "R": c["R"], "Q_f": c["Q_f"], "N": int(c["N"]),
            "tau": float(c["tau"]), "tau_exact": c.get("tau_exact"), "r_bar": c.get("r_bar"), "eps": c.get("eps"),
            "mu": c.get("mu"), "u_rounding": c.get("u_rounding"), "constraints": plant.constraints,
            "scheme": plant.scheme, "initial_input_boxes": c.get("initial_input_boxes"), "tube": c.get("tube"),
            "vertex_plans": design.vertex_plans or [], "region": c.get("region")}
    sets = {key: set_to_json(design.sets.get(key)) for key in SET_KEYS}
    return jsonable({"plant": plant.name, "verdict": verdict, "verdict_text": text, "claims": claims, "sets": sets,
                     "controller": ctrl, "design": {"status": design.status, "reasons": design.reasons,
                                                    "margins": design.margins, "checks": design.checks,
                                                    "info": design.info},
                     "campaign": campaign, "timing": timing, "provenance": prov})
