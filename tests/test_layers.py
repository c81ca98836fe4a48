"""The one-way layering of the package, drawn from its import statements (every ``import`` and
``from … import``, at module level or inside a function): each layer imports only from the
layers above it — errors, plant, symbolic, intervals, sets, reach, rmpc, sim, proofs_checks,
report, cli (``verifiedrmpc/__init__``, ``__main__`` and the ``testing`` helpers stand outside).
Checked on the real tree and, so that the check can fail, on a planted upward import."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORDER = ["errors", "plant", "symbolic", "intervals", "sets", "reach", "rmpc", "sim", "proofs_checks", "report", "cli"]


def _layer(rel):
    if rel[0] == "proofs_checks":
        return "proofs_checks"
    name = rel[1][:-3] if rel[1].endswith(".py") else rel[1]
    return name if name in ORDER else None


def _target(node, name, rel):
    if isinstance(node, ast.ImportFrom) and node.level:
        parts = list(rel[:-1])[:len(rel) - node.level] + (node.module.split(".") if node.module else [])
    else:
        parts = name.split(".")
    if parts[0] == "proofs_checks":
        return "proofs_checks"
    return parts[1] if parts[0] == "verifiedrmpc" and len(parts) > 1 and parts[1] in ORDER else None


def upward_imports(files):
    """``[(file, line, from_layer, to_layer)]`` for every import of a layer below the file's."""
    out = []
    for rel, text in files:
        src = _layer(rel)
        if src is None:
            continue
        for node in ast.walk(ast.parse(text)):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            for name in names:
                to = _target(node, name, rel)
                if to is not None and ORDER.index(to) > ORDER.index(src):
                    out.append(("/".join(rel), node.lineno, src, to))
    return out


def _tree():
    paths = list((ROOT / "verifiedrmpc").rglob("*.py")) + list((ROOT / "proofs_checks").rglob("*.py"))
    return [(p.relative_to(ROOT).parts, p.read_text(encoding="utf-8")) for p in paths]


def test_every_layer_imports_only_from_the_layers_above_it():
    assert upward_imports(_tree()) == []


def test_an_upward_import_is_found():
    planted = [(("verifiedrmpc", "sets", "box.py"), "def f():\n    from ..rmpc import offline\n"),
               (("verifiedrmpc", "intervals", "fast.py"), "import verifiedrmpc.reach.model\n"),
               (("proofs_checks", "x.py"), "from verifiedrmpc.report import render\n"),
               (("verifiedrmpc", "reach", "y.py"), "from ..sets import Box\nfrom ..intervals import fast\n")]
    assert [(f, to) for f, _, _, to in upward_imports(planted)] == [
        ("verifiedrmpc/sets/box.py", "rmpc"), ("verifiedrmpc/intervals/fast.py", "reach"), ("proofs_checks/x.py", "report")]
