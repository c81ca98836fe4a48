"""``python -m proofs_checks.recheck CERT.json [--plant FILE]`` (also ``verifiedrmpc recheck``).

Exit status: 0 when every claim the certificate marks *pass* is confirmed and none is refuted
that it does not itself mark *fail*; 1 otherwise; 2 on a malformed certificate or a plant that does not match it.
"""

import argparse
import sys

from . import RecheckError, loads, passed, recheck, recheck_text


def main(argv=None, out=None):
    out = out or sys.stdout
    parser = argparse.ArgumentParser(prog="verifiedrmpc recheck", description=__doc__.split("\n")[0])
    parser.add_argument("certificate", help="a certificate written by `verifiedrmpc certify --json`")
    parser.add_argument("--plant", help="the plant file (default: the certificate's plant, by embedded name)")
    args = parser.parse_args(argv)
    try:
        with open(args.certificate, encoding="utf-8") as fh:
            cert = loads(fh.read())
    except (OSError, ValueError, RecursionError) as exc:
        print(f"verifiedrmpc recheck: error: {args.certificate}: {exc}", file=sys.stderr)
        return 2
    try:
        results = recheck(cert, args.plant)
    except RecheckError as exc:
        print(f"verifiedrmpc recheck: error: {args.certificate}: {exc}", file=sys.stderr)
        return 2
    print(recheck_text(results), file=out)
    stated = [r for r in results if r["stated"] == "pass"]
    ok = sum(r["status"] == "confirmed" for r in stated)
    others = [r["id"] for r in results if r["stated"] is None and r["status"] in ("refuted", "not confirmed")]
    print(f"re-checked independently: {ok}/{len(stated)} of the claims the certificate passes confirmed"
          + (f"; not confirmed or refuted besides: {', '.join(others)}" if others else ""), file=out)
    return 0 if passed(results, cert) else 1


if __name__ == "__main__":
    sys.exit(main())
