"""The set layer's own rules, read from its source: the set types import each other one way,
directed rounding goes through intervals/rounding.py, float thresholds are named in
tolerances.py, and docstrings do not call an enclosure exact."""

import ast
import pathlib
import tokenize

from verifiedrmpc.intervals import rounding
from verifiedrmpc.sets import Box, Zonotope
from verifiedrmpc.sets import rigor

SETS = pathlib.Path(__file__).resolve().parents[2] / "verifiedrmpc" / "sets"


def _imports(path):
    """Modules of the package a source file imports (module level or inside functions)."""
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
            out.add(node.module.split(".")[0])
        elif isinstance(node, ast.ImportFrom) and node.level == 1:
            out.update(alias.name for alias in node.names)
    return out


def test_set_types_import_each_other_one_way():
    """Issue 6: box <-> hpolytope <-> zonotope imported each other (function-level imports).  The
    import graph of the set layer, function-level imports included, has no cycle, and the order
    is box <- hpolytope <- zonotope."""
    modules = {p.stem: _imports(p) for p in SETS.glob("*.py") if p.stem != "__init__"}
    assert "hpolytope" not in modules["box"] and "zonotope" not in modules["box"]
    assert "zonotope" not in modules["hpolytope"]
    state = {}

    def visit(m, stack):
        state[m] = "open"
        for dep in modules.get(m, ()):
            assert state.get(dep) != "open", f"import cycle: {' -> '.join(stack + [m, dep])}"
            if dep in modules and dep not in state:
                visit(dep, stack + [m])
        state[m] = "done"

    for m in modules:
        if m not in state:
            visit(m, [])


def test_rigor_rounds_through_the_rounding_module():
    """Issue 6: sets/rigor.py stepped floats on its own; now through intervals/rounding.py."""
    assert rigor.dn is rounding.down_array and rigor.up is rounding.up_array
    assert "nextafter" not in (SETS / "rigor.py").read_text()


def test_thresholds_are_named_in_the_tolerances_module():
    """Issue 6: 1e8 in hpolytope.py, 1e-9 in zonotope.py.  No module of the set layer but
    tolerances.py has a float literal written with an exponent (rigor.py's IEEE constants are
    written as powers of two)."""
    for path in SETS.glob("*.py"):
        if path.name == "tolerances.py":
            continue
        with path.open("rb") as fh:
            for tok in tokenize.tokenize(fh.readline):
                if tok.type == tokenize.NUMBER and "e" in tok.string.lower() and not tok.string.lower().startswith("0x"):
                    assert path.name == "rigor.py" and tok.string == "5e-324", \
                        f"{path.name}:{tok.start[0]}: literal {tok.string} (name it in tolerances.py)"


def test_box_docstrings_do_not_call_an_enclosure_exact():
    """Issue 6: box.py said "Exact" for the zonotope that encloses the box."""
    assert "containing the box" in Zonotope.from_box.__doc__
    assert "Exact" not in (Box.center_radius_outer.__doc__ or "")
