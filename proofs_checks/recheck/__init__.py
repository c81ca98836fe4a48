"""An independent re-checker of certificates: ``verifiedrmpc recheck CERT.json [--plant FILE]``.

A certificate rests on the whole tool (its interval kernels, the compiled code, the libm
accuracy assumption of the fast backend, the LP solver).  This subpackage re-establishes the
rigorous claims from the certificate's numbers with other arithmetic: Arb balls (python-flint)
for everything nonlinear, exact rationals for everything linear, and its own SymPy derivation of
the feedback linearization from the parsed plant.  It imports nothing of
``verifiedrmpc.intervals``, ``.sets``, ``.reach``, ``.rmpc`` or the compiled kernel (a test
checks it); it shares only the plant parser.  SciPy's LP solver proposes dual multipliers, which
are verified exactly (:mod:`.linear`): a search, never trusted.

Each claim is ``confirmed``, ``refuted`` (a proven counterexample) or ``not confirmed`` (with
why: undecided within the budget, or a claim this re-checker does not cover yet).
"""

import hashlib
import json
import time

from .claims import CHECKS, CONFIRMED, NOT, REFUTED, Context, given_sets
from .evidence import Evidence, claim
from .derive import derive

__all__ = ["recheck", "recheck_text", "summary", "passed", "RecheckError", "CONFIRMED", "REFUTED", "NOT"]


class RecheckError(ValueError):
    """A malformed certificate or a plant file that does not match it (exit 2)."""


def _plant(cert, plant_arg):
    from verifiedrmpc.errors import VerifiedRMPCError
    from verifiedrmpc.plant import embedded_plants, load_plant
    name = plant_arg or (cert.get("plant") if cert.get("plant") in dict(embedded_plants()) else
                         cert.get("provenance", {}).get("plant_source"))
    try:
        plant = load_plant(name)
    except VerifiedRMPCError as exc:
        raise RecheckError(f"plant {name!r}: {exc}") from None
    want = cert.get("provenance", {}).get("plant_sha256")
    got = hashlib.sha256(plant.text.encode("utf-8")).hexdigest()
    if want != got:
        raise RecheckError(f"plant {name!r}: its text's SHA-256 {got[:16]}… does not match the certificate's "
                           f"provenance.plant_sha256 {str(want)[:16]}…")
    return plant


def _validate(cert):
    import jsonschema
    from importlib import resources
    schema = json.loads(resources.files("proofs_checks").joinpath("schema.json").read_text(encoding="utf-8"))
    try:
        jsonschema.validate(cert, schema)
    except jsonschema.ValidationError as exc:
        where = "/".join(str(p) for p in exc.absolute_path) or "(top level)"
        raise RecheckError(f"the certificate does not follow its schema at {where}: {exc.message[:200]}") from None


def recheck(cert, plant_arg=None, progress=None, only=None, replay=True):
    """Re-check a certificate (a dict); returns a list of ``{id, status, detail, time_s, stated,
    evidence}``.

    ``only`` restricts the claims re-checked to those ids (the given sets are always checked).
    With ``replay`` the evidence the certificate carries (``recheck.evidence``: subdivisions and
    LP bases, :mod:`.evidence`) is verified first and searched again only where it does not
    verify; ``evidence`` is what this run found, for the certificate.

    ``stated`` is the status the certificate gives the claim.  Raises :class:`RecheckError` on a
    certificate that does not follow the schema or a plant whose text does not match it.
    """
    _validate(cert)
    if not isinstance(cert.get("derivation"), dict) or not {"T", "T_inv", "relative_degree"} <= set(cert["derivation"]):
        raise RecheckError("the certificate has no derivation section with T, T_inv and relative_degree")
    plant = _plant(cert, plant_arg)
    degrees = [int(d) for d in json.loads(cert["derivation"]["relative_degree"])] \
        if isinstance(cert["derivation"]["relative_degree"], str) else list(cert["derivation"]["relative_degree"])
    ctx = Context(cert, plant, derive(plant, degrees))
    stated = {c["id"]: c["status"] for c in cert["claims"]}
    out = []
    t0 = time.perf_counter()
    status, detail = given_sets(ctx)
    out.append({"id": "given_sets", "status": status, "detail": detail, "time_s": time.perf_counter() - t0,
                "stated": None})
    stored = (cert.get("recheck") or {}).get("evidence") or {} if replay else {}
    for cid, check in CHECKS.items():
        if only is not None and cid not in only:
            continue
        if progress is not None:
            progress(cid)
        t0 = time.perf_counter()
        ev = Evidence(stored.get(cid))
        try:
            with claim(ev):
                status, detail = check(ctx)
        except Exception as exc:  # noqa: BLE001 - a check that cannot complete confirms nothing
            status, detail = NOT, f"the check could not complete: {type(exc).__name__}: {exc}"
        if ev.text():
            detail = f"{detail} [{ev.text()}]"
        out.append({"id": cid, "status": status, "detail": detail, "time_s": time.perf_counter() - t0,
                    "stated": stated.get(cid), "evidence": ev.recorded})
    return out


def summary(cert, plant_arg=None):
    """What ``certify`` records of the re-check: ``{confirmed, of, text, claims, time_s,
    evidence}`` (``of`` counts the claims the certificate passes; ``claims`` every result;
    ``evidence`` what a later re-check replays)."""
    t0 = time.perf_counter()
    try:
        results = recheck(cert, plant_arg)
    except RecheckError as exc:
        return {"confirmed": 0, "of": 0, "text": f"not run: {exc}", "claims": [], "time_s": time.perf_counter() - t0}
    stated = [r for r in results if r["stated"] == "pass"]
    ok = sum(r["status"] == CONFIRMED for r in stated)
    refuted = [r["id"] for r in results if r["status"] == REFUTED and r["stated"] != "fail"]
    agreed = [r["id"] for r in results if r["status"] == REFUTED and r["stated"] == "fail"]
    text = (f"{ok}/{len(stated)} confirmed" + (f"; refuted: {', '.join(refuted)}" if refuted else "") +
            (f"; refuted as the certificate states: {', '.join(agreed)}" if agreed else ""))
    return {"confirmed": ok, "of": len(stated), "text": text, "time_s": time.perf_counter() - t0,
            "claims": [{k: r[k] for k in ("id", "status", "detail")} for r in results],
            "evidence": {r["id"]: r["evidence"] for r in results if r.get("evidence") and any(r["evidence"].values())}}


def passed(results, cert=None):
    """Exit 0 condition: nothing refuted that the certificate does not itself mark *fail*, the
    given sets confirmed, every claim the certificate marks *pass* confirmed; and for a certificate whose verdict is *certified*, every rigorous
    claim present and either passed and confirmed or *not applicable* on both sides (a certified
    verdict with a claim skipped, inconclusive or missing is not confirmed)."""
    if any(r["status"] == REFUTED and r["stated"] != "fail" for r in results):
        return False                   # (a claim the certificate itself fails may well be refuted)
    if any(r["id"] == "given_sets" and r["status"] != CONFIRMED for r in results):
        return False
    if not all(r["status"] == CONFIRMED for r in results if r["stated"] == "pass"):
        return False
    if cert is not None and cert.get("verdict") == "certified":
        for r in results:
            if r["id"] == "given_sets":
                continue
            ok = (r["stated"] == "pass" and r["status"] == CONFIRMED) or \
                (r["stated"] == "not_applicable" and r["status"] == "not applicable")
            if not ok:
                return False
    return True


def recheck_text(results):
    """One line per claim."""
    width = max(len(r["id"]) for r in results)
    return "\n".join(f"  {r['id']:<{width}}  {r['status']:<13}  {r['detail']}" for r in results)
