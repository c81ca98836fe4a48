"""Regenerate the plant gallery: ``python reports/gallery/regenerate.py [NAME ...]``.

Every gallery plant goes through the three commands a user runs on a new plant:

1. ``verifiedrmpc derive PLANT`` (the symbolic derivation and its checks on X ⊕ E);
2. ``verifiedrmpc certify PLANT`` with the plant file as written (``reports/gallery/NAME.json``,
   ``.html``);
3. ``verifiedrmpc tune PLANT`` (the design synthesis, with the ranges listed below), whose
   ``[controller]`` block is pasted verbatim in place of the file's own into
   ``reports/gallery/NAME-tuned.toml``, then ``certify`` on that file (``NAME-tuned.json``,
   ``.html``).

It writes ``reports/gallery/summary.json`` (every exit status, time and verdict) and the table of
``docs/gallery.md`` between its two marker lines.  The exit status is 0 when every command exited
with 0 or 1 (a refusal is a result) and 1 when any exited with 2 or 3 (a crash or a usage error on
a valid file: a defect of the tool).  Names restrict the run to those plants (the table keeps the
others' last rows); ``--reuse-tune`` keeps each plant's last tuned file and tune record and runs
the other commands again; ``--table-only`` rewrites the table (and the summary's rows) from the
committed summary and certificates without running anything.  It takes about an hour on two
cores.
"""

import json
import math
import os
import re
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
DOC = os.path.join(ROOT, "docs", "gallery.md")
SUMMARY = os.path.join(HERE, "summary.json")
EMBEDDED = os.path.join(ROOT, "verifiedrmpc", "plant", "embedded")
CAMPAIGN = ["--runs", "20", "--steps", "60"]
# runs long enough to show the convergence the stability claim asks for: 60 steps are 3 s of the
# pendulum but 0.3 s of the arm (5 ms period, joint accelerations of about 0.5 rad/s^2 in V)
STEPS = {"two-link-arm": "600"}
BEGIN, END = "<!-- gallery table: begin -->", "<!-- gallery table: end -->"

# name, plant (a path relative to the repository, or an embedded plant's name), tune options
PLANTS = [
    ("pendulum", "docs/gallery/pendulum.toml", ["--budget-s", "300", "--tau", "0.02:0.1", "--N", "10:30"]),
    ("vanderpol", "docs/gallery/vanderpol.toml", ["--budget-s", "300", "--tau", "0.02:0.1", "--N", "10:30"]),
    ("dcmotor", "docs/gallery/dcmotor.toml", ["--budget-s", "420", "--tau", "0.01:0.05", "--N", "10:30"]),
    ("two-link-arm", "docs/gallery/two-link-arm.toml", ["--budget-s", "420", "--tau", "0.0025:0.01", "--N", "10:30"]),
    ("example2d", "example2d", ["--budget-s", "300"]),
    ("manipulator", "manipulator", ["--budget-s", "600"]),
]


def _run(cmd):
    """``(exit status, stdout, stderr, seconds)`` of a command run from the repository root."""
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "verifiedrmpc"] + cmd, capture_output=True, text=True, cwd=ROOT)
    return proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - start


def stderr_tail(text):
    """The last 300 characters of a command's standard error for the committed summary, with
    the paths of this machine (the repository, the Python installation, the home folder) written
    as ``<repository>``, ``<python>`` and ``~``: a traceback must not put them in the summary."""
    for path, name in ((ROOT, "<repository>"), (sys.prefix, "<python>"), (sys.base_prefix, "<python>"),
                       (os.path.expanduser("~"), "~")):
        if path and path != os.sep:
            text = text.replace(path, name)
    return text.strip()[-300:]


def plant_text(plant):
    """The text of a gallery plant (a repository path or an embedded name)."""
    path = os.path.join(ROOT, plant) if plant.endswith(".toml") else os.path.join(EMBEDDED, plant + ".toml")
    with open(path, encoding="utf-8") as fh:
        return fh.read()


def with_controller(text, block, command):
    """The plant text with its ``[controller]`` table replaced by ``block`` (verbatim)."""
    start = re.search(r"^\[controller\][^\n]*\n", text, re.M)
    if start is None:
        raise ValueError("the plant file has no [controller] table")
    nxt = re.search(r"^\[", text[start.end():], re.M)
    rest = text[start.end() + nxt.start():] if nxt else ""
    head = text[:start.start()]
    note = f"# [controller] below pasted verbatim from `verifiedrmpc {' '.join(command)}`\n"
    return head + note + block.strip() + "\n" + ("\n" + rest if rest else "")


def tune_block(stdout):
    """The ``[controller]`` block ``tune`` printed (from its header to the end)."""
    i = stdout.find("[controller]")
    return stdout[i:] if i >= 0 else None


def _relative_gm(inner, outer):
    """Geometric mean of a box's widths relative to another's."""
    ratios = [(b - a) / (d - c) for a, b, c, d in zip(inner["lower"], inner["upper"], outer["lower"], outer["upper"])]
    return math.exp(sum(math.log(r) for r in ratios) / len(ratios)) if all(r > 0 for r in ratios) else 0.0


def _region_relative(cert):
    """The start region's volume-equivalent width relative to X's, (vol 𝒳0 / vol X)^(1/n), from
    the report's Monte Carlo estimate (``regions.region_volume``); None without a region."""
    est = ((cert.get("regions") or {}).get("region_volume") or {}).get("estimate")
    X = cert["sets"]["X"]
    if not est or "lower" not in X:
        return None
    widths = [b - a for a, b in zip(X["lower"], X["upper"])]
    return (est / math.prod(widths)) ** (1.0 / len(widths))


def certificate_row(path):
    """What the table shows of one certificate."""
    with open(path, encoding="utf-8") as fh:
        cert = json.load(fh)
    sets, design = cert["sets"], cert["design"]
    x0 = sets.get("X0")
    failed = [c["id"] for c in cert["claims"] if c["status"] not in ("pass", "not_applicable")]
    return {
        "verdict": cert["verdict"],
        "scheme": cert["controller"].get("scheme"),
        "tau": cert["controller"].get("tau_exact") or cert["controller"].get("tau"),
        "N": cert["controller"].get("N"),
        "E_rel": _relative_gm(sets["E"], sets["X"]),
        "X0_rel": _relative_gm(x0, sets["X"]) if isinstance(x0, dict) and "lower" in x0 else None,
        "region_rel": _region_relative(cert),
        "design_s": cert["timing"].get("design_s"),
        "total_s": cert["timing"].get("total_s"),
        "reasons": design.get("reasons", []),
        "failed": failed,
    }


def _campaign(name):
    return ["--runs", CAMPAIGN[1], "--steps", STEPS.get(name, CAMPAIGN[3])]


def run_plant(name, plant, tune_opts, previous=None):
    """Every command for one gallery plant; returns its summary entry.  With ``previous`` (the
    plant's last entry, ``--reuse-tune``) the last tune's block and record are kept instead of
    tuning again."""
    out = {"name": name, "plant": plant, "commands": {}}
    base = os.path.join("reports", "gallery", name)
    code, stdout, stderr, secs = _run(["derive", plant])
    out["commands"]["derive"] = {"exit": code, "s": round(secs, 1), "stderr": stderr_tail(stderr)}
    cmd = ["certify", plant, "--json", base + ".json", "--html", base + ".html"] + _campaign(name)
    code, stdout, stderr, secs = _run(cmd)
    out["commands"]["certify"] = {"exit": code, "s": round(secs, 1), "stderr": stderr_tail(stderr)}
    if code in (0, 1):
        out["as_written"] = certificate_row(os.path.join(ROOT, base + ".json"))
    tcmd = ["tune", plant] + tune_opts
    tuned = base + "-tuned.toml"
    if previous is not None and "tune" in previous["commands"] and os.path.exists(os.path.join(ROOT, tuned)):
        out["commands"]["tune"] = previous["commands"]["tune"]
        code, block = out["commands"]["tune"]["exit"], None
    else:
        code, stdout, stderr, secs = _run(tcmd)
        out["commands"]["tune"] = {"exit": code, "s": round(secs, 1), "stderr": stderr_tail(stderr),
                                   "summary": [ln for ln in stdout.splitlines() if ln.startswith("#")]}
        block = tune_block(stdout) if code in (0, 1) else None
        if code == 0 and block:
            with open(os.path.join(ROOT, tuned), "w", encoding="utf-8") as fh:
                fh.write(with_controller(plant_text(plant), block, tcmd))
    if code == 0 and (block or previous is not None):
        cmd = ["certify", tuned, "--json", base + "-tuned.json", "--html", base + "-tuned.html"] + _campaign(name)
        code, stdout, stderr, secs = _run(cmd)
        out["commands"]["certify_tuned"] = {"exit": code, "s": round(secs, 1), "stderr": stderr_tail(stderr)}
        if code in (0, 1):
            out["tuned"] = certificate_row(os.path.join(ROOT, base + "-tuned.json"))
    return out


def _pct(value):
    return "—" if value is None else f"{100 * value:.3g} %"


def _why(row):
    if row["verdict"] == "certified":
        return "every claim holds"
    reasons = "; ".join(row["reasons"]) or ", ".join(row["failed"]) + " did not pass"
    return reasons if len(reasons) <= 240 else reasons[:237] + "…"


def table(entries):
    """The Markdown table of the gallery."""
    lines = ["| plant | n / m | configuration | scheme | E / X | X0 / X | 𝒳0 / X | design s | certify s | verdict and why |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for e in entries:
        nm = e.get("dims", "")
        for key, label in (("as_written", "as written"), ("tuned", "tuned")):
            row = e.get(key)
            if row is None:
                cmd = "certify" if key == "as_written" else "tune"
                c = e["commands"].get(cmd, {})
                if key == "tuned" and c.get("exit") == 1:
                    why = "tune found no certifiable configuration: " + " ".join(c.get("summary", [])[:2])
                    lines.append(f"| {e['name']} | {nm} | tuned | — | — | — | — | — | {c.get('s', '—')} | refused: {why} |")
                elif c:
                    lines.append(f"| {e['name']} | {nm} | {label} | — | — | — | — | — | — | exit {c.get('exit')}: "
                                 f"{c.get('stderr', '')[-160:]} |")
                continue
            secs = e["commands"]["certify" if key == "as_written" else "certify_tuned"]["s"]
            tune_s = f" (tune {e['commands']['tune']['s']:.0f} s)" if key == "tuned" else ""
            lines.append(f"| {e['name']} | {nm} | {label}{tune_s}: τ = {row['tau']}, N = {row['N']} | {row['scheme']} | "
                         f"{_pct(row['E_rel'])} | {_pct(row['X0_rel']) if row['verdict'] == 'certified' else '—'} | "
                         f"{_pct(row.get('region_rel')) if row['verdict'] == 'certified' else '—'} | "
                         f"{row['design_s']:.0f} | {secs:.0f} | **{row['verdict']}**: {_why(row)} |")
    return "\n".join(lines)


def write_doc(entries):
    with open(DOC, encoding="utf-8") as fh:
        doc = fh.read()
    i, j = doc.index(BEGIN), doc.index(END)
    doc = doc[:i + len(BEGIN)] + "\n" + table(entries) + "\n" + doc[j:]
    with open(DOC, "w", encoding="utf-8") as fh:
        fh.write(doc)


def main(argv=None):
    names = list(sys.argv[1:] if argv is None else argv)
    reuse = "--reuse-tune" in names
    if "--table-only" in names:           # the table again from the committed summary and certificates
        with open(SUMMARY, encoding="utf-8") as fh:
            entries = json.load(fh)
        for e in entries:
            base = os.path.join(ROOT, "reports", "gallery", e["name"])
            for key, suffix in (("as_written", ""), ("tuned", "-tuned")):
                if e.get(key) is not None:
                    e[key] = certificate_row(base + suffix + ".json")
        with open(SUMMARY, "w", encoding="utf-8") as fh:
            json.dump(entries, fh, indent=1)
        write_doc(entries)
        return 0
    names = [n for n in names if n != "--reuse-tune"]
    previous = {}
    if os.path.exists(SUMMARY):
        with open(SUMMARY, encoding="utf-8") as fh:
            previous = {e["name"]: e for e in json.load(fh)}
    entries = []
    for name, plant, opts in PLANTS:
        if names and name not in names:
            if name in previous:
                entries.append(previous[name])
            continue
        entry = run_plant(name, plant, opts, previous.get(name) if reuse else None)
        from verifiedrmpc.plant import load_plant
        p = load_plant(plant if not plant.endswith(".toml") else os.path.join(ROOT, plant))
        entry["dims"] = f"{len(p.states)} / {len(p.inputs)}"
        entries.append(entry)
        codes = {k: c["exit"] for k, c in entry["commands"].items()}
        print(f"{name}: " + ", ".join(f"{k} exit {v} ({entry['commands'][k]['s']:.0f} s)" for k, v in codes.items()),
              flush=True)
        with open(SUMMARY, "w", encoding="utf-8") as fh:
            json.dump(entries, fh, indent=1)
    write_doc(entries)
    bad = [e["name"] for e in entries if any(c["exit"] not in (0, 1) for c in e["commands"].values())]
    if bad:
        print("a command exited with 2 or 3 on a valid gallery plant: " + ", ".join(bad), file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
