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
from .fields import stated_fields, verdict
from .validate import CertificateError, key_path, RecheckError, loads, numbers, ranges

__all__ = ["recheck", "recheck_text", "summary", "attach", "passed", "loads", "RecheckError", "CertificateError", "CONFIRMED",
           "REFUTED", "NOT"]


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
        raise CertificateError(key_path(tuple(exc.absolute_path)),
                               f"the certificate does not follow its schema: {exc.message[:200]}") from None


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
    numbers(cert)
    _validate(cert)
    if not isinstance(cert.get("derivation"), dict) or not {"T", "T_inv", "relative_degree"} <= set(cert["derivation"]):
        raise RecheckError("the certificate has no derivation section with T, T_inv and relative_degree")
    plant = _plant(cert, plant_arg)
    degrees = cert["derivation"]["relative_degree"]
    if isinstance(degrees, str):
        try:
            degrees = json.loads(degrees)
        except ValueError:
            degrees = None
    if not isinstance(degrees, list) or not all(isinstance(d, int) and not isinstance(d, bool) and d >= 1
                                                for d in degrees):
        raise CertificateError("derivation.relative_degree", f"expected a list of positive integers, found {degrees!r}")
    if sum(degrees) != len(plant.states) or len(degrees) != len(plant.inputs):
        raise CertificateError("derivation.relative_degree", f"{degrees} for a plant of {len(plant.states)} states "
                               f"and {len(plant.inputs)} inputs")
    ranges(cert, len(plant.states), len(plant.inputs))
    ctx = Context(cert, plant, derive(plant, degrees))
    stated = {c["id"]: c["status"] for c in cert["claims"]}
    out = []
    t0 = time.perf_counter()
    for cid, check in (("given_sets", given_sets), ("stated_fields", stated_fields), ("verdict", verdict)):
        t0 = time.perf_counter()
        status, detail = _run(check, ctx, Evidence(None))
        out.append({"id": cid, "status": status, "detail": detail, "time_s": time.perf_counter() - t0,
                    "stated": None})
    stored = (cert.get("recheck") or {}).get("evidence") or {} if replay else {}
    for cid, check in CHECKS.items():
        if only is not None and cid not in only:
            continue
        if progress is not None:
            progress(cid)
        t0 = time.perf_counter()
        ev = Evidence(stored.get(cid))
        status, detail = _run(check, ctx, ev)
        note = ""
        if status != CONFIRMED and any(ev.replayed.values()):
            # evidence only costs time: a verdict reached with replayed items is not final unless it
            # confirms (a loose but valid basis can leave a true bound undecided); search afresh,
            # forgetting what the claims cached under that evidence
            ctx.cache.clear()
            ev = Evidence(None)
            status, detail = _run(check, ctx, ev)
            note = "the replayed evidence did not confirm: searched again; "
        if ev.text() or note:
            detail = f"{detail} [{note}{ev.text()}]"
        out.append({"id": cid, "status": status, "detail": detail, "time_s": time.perf_counter() - t0,
                    "stated": stated.get(cid), "evidence": ev.recorded})
    return out


#: what every re-check establishes before the claims, and every exit 0 needs: the given sets, the
#: stated fields no claim contains, and a verdict its claims support
PRELIMINARY = ("given_sets", "stated_fields", "verdict")


def _run(check, ctx, ev):
    """``check(ctx)`` with ``ev`` the current evidence; a check that raises confirms nothing."""
    try:
        with claim(ev):
            return check(ctx)
    except Exception as exc:  # noqa: BLE001 - a check that cannot complete confirms nothing
        return NOT, f"the check could not complete: {type(exc).__name__}: {exc}"


def summary(cert, plant_arg=None):
    """What ``certify`` records of the re-check: ``{confirmed, of, text, claims, time_s,
    evidence}`` (``of`` counts the claims the certificate passes; ``claims`` every result;
    ``evidence`` what a later re-check replays)."""
    t0 = time.perf_counter()
    try:
        results = recheck(cert, plant_arg)
    except RecheckError as exc:
        return {"confirmed": 0, "of": 0, "text": f"not run: {exc}", "claims": [], "time_s": time.perf_counter() - t0,
                "complete": False}
    stated = [r for r in results if r["stated"] == "pass"]
    ok = sum(r["status"] == CONFIRMED for r in stated)
    refuted = [r["id"] for r in results if r["status"] == REFUTED and r["stated"] != "fail"]
    agreed = [r["id"] for r in results if r["status"] == REFUTED and r["stated"] == "fail"]
    text = (f"{ok}/{len(stated)} confirmed" + (f"; refuted: {', '.join(refuted)}" if refuted else "") +
            (f"; refuted as the certificate states: {', '.join(agreed)}" if agreed else ""))
    return {"confirmed": ok, "of": len(stated), "text": text, "time_s": time.perf_counter() - t0,
            "complete": passed(results, cert),
            "claims": [{k: r[k] for k in ("id", "status", "detail")} for r in results],
            "evidence": {r["id"]: r["evidence"] for r in results if r.get("evidence") and any(r["evidence"].values())}}


def attach(cert, plant_arg=None):
    """Re-check ``cert`` and record it (``cert["recheck"]``, :func:`summary`).  A *certified*
    certificate whose re-check is not complete keeps the tool's verdict, but its text begins
    ``certified; independent re-check: k of n confirmed (claim: why; …)``, so that it never reads
    like a fully confirmed one.  Returns the record."""
    rec = summary(cert, plant_arg)
    cert["recheck"] = rec
    if cert.get("verdict") == "certified" and not rec["complete"]:
        why = [f"{r['id']}: {r['status']}, {r['detail'][:160]}" for r in rec["claims"]
               if r["status"] not in (CONFIRMED, "not applicable")]
        rest = cert.get("verdict_text", "certified")
        rest = rest[len("certified"):].lstrip() if rest.startswith("certified") else rest
        cert["verdict_text"] = (f"certified; independent re-check: {rec['confirmed']} of {rec['of']} confirmed "
                                f"({'; '.join(why) or rec['text']}) — {rest}")
    return rec


def passed(results, cert=None):
    """Exit 0 condition: nothing refuted that the certificate does not itself mark *fail*, the
    given sets confirmed, every claim the certificate marks *pass* confirmed; and for a certificate whose verdict is *certified*, every rigorous
    claim present and either passed and confirmed or *not applicable* on both sides (a certified
    verdict with a claim skipped, inconclusive or missing is not confirmed)."""
    if any(r["status"] == REFUTED and r["stated"] != "fail" for r in results):
        return False                   # (a claim the certificate itself fails may well be refuted)
    if any(r["id"] in PRELIMINARY and r["status"] != CONFIRMED for r in results):
        return False
    if not all(r["status"] == CONFIRMED for r in results if r["stated"] == "pass"):
        return False
    if cert is not None and cert.get("verdict") == "certified":
        for r in results:
            if r["id"] in PRELIMINARY:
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
