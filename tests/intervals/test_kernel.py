"""The compiled one-box programs give the very doubles of the Python programs (bit for bit).

Their soundness rests on this equality: the Python programs are what the soundness tests of
this package check against 200-bit values (they now run through the compiled path too).
"""

import math
import os
import subprocess
import sys

import numpy as np
import pytest
import sympy
from hypothesis import given, settings
from hypothesis import strategies as st

import verifiedrmpc as vr
from verifiedrmpc.errors import DomainError
from verifiedrmpc.intervals import interval_function, kernel
from verifiedrmpc.reach import compile_plant

pytestmark = pytest.mark.skipif(not kernel.ENABLED, reason="Numba is not available or VERIFIEDRMPC_KERNEL=0")

x, y = sympy.symbols("x y", real=True)
# every compiled operation, alone and composed (powi, recip, div, sqrt, exp, sin, cos, sqr, neg)
EXPRESSIONS = [
    x + y, x - y, x * y, x / y, -x, 1 / x, x ** 2, x ** 3, x ** -3, x ** 6, sympy.sqrt(x), sympy.exp(x),
    sympy.sin(x), sympy.cos(x), sympy.sin(x) * sympy.cos(y) + x ** 3 - y / (x + 3),
    sympy.sqrt(x ** 2 + y ** 2 + 1) * sympy.exp(-y ** 2), (x * y - 2) ** 4 / (1 + x ** 2),
    sympy.Matrix([[sympy.sin(x + y), x * sympy.cos(x * y)], [sympy.exp(x) - y, 3 * x ** 5 - sympy.pi * y]]),
]


def _same(a, b):
    """Bit-for-bit equality of two pairs of float lists (NaN equal to NaN, -0.0 not equal to 0.0)."""
    return repr(a) == repr(b)


def _run_both(prog, lo, hi):
    """(compiled result or None, Python result or the DomainError's type)."""
    runner = kernel.natural_program if prog.kernel is not None and len(prog.kernel) == 4 else kernel.mean_value_program
    compiled = runner(prog.kernel, lo, hi)
    try:
        python = prog.run_python(lo, hi)
    except DomainError:
        python = DomainError
    return compiled, python


def _programs(fn):
    fn.enclose_box([0.5] * fn.n, [0.6] * fn.n)          # builds the one-box programs
    return [p for p in (fn._box, fn._mv_box) if p is not None]


coordinate = st.one_of(
    st.floats(-60, 60, allow_nan=False),
    st.sampled_from([0.0, -0.0, 1.0, -1.0, math.pi / 2, -math.pi / 2, 3 * math.pi, 1e-300, -5e-324, 2.0 ** 20]),
)
width = st.one_of(st.just(0.0), st.floats(1e-15, 20.0), st.sampled_from([math.inf, 7.0, 1e-300]))


@settings(max_examples=400)
@given(st.integers(0, len(EXPRESSIONS) - 1), st.lists(st.tuples(coordinate, width), min_size=2, max_size=2))
def test_compiled_programs_equal_the_python_ones(index, sides):
    """400 examples x 2 programs: equal bounds, or the compiled one hands over to Python."""
    fn = interval_function(EXPRESSIONS[index], (x, y))
    lo = [c for c, _ in sides]
    hi = [c + w for c, w in sides]
    for prog in _programs(fn):
        assert prog.kernel is not None
        compiled, python = _run_both(prog, lo, hi)
        if compiled is None:
            continue                    # handed over: the Python program decides (raises or returns)
        assert python is not DomainError, f"compiled result where Python raises: {lo}, {hi}"
        assert _same(compiled, python), (lo, hi, compiled, python)


def test_domain_failures_hand_over_to_python():
    fn = interval_function(x / y + sympy.sqrt(x), (x, y))
    for prog in _programs(fn):
        compiled, python = _run_both(prog, [1.0, -1.0], [2.0, 1.0])
        assert compiled is None and python is DomainError
    with pytest.raises(DomainError, match="division"):
        fn.natural_box([1.0, -1.0], [2.0, 1.0])


@pytest.mark.parametrize("name", ["manipulator", "coupled-oscillators", "example2d"])
def test_plant_programs_equal_the_python_ones(name):
    """Every one-box program the reach layer runs, 120 random boxes each (widths 1e-12 .. 3)."""
    m = compile_plant(vr.load_plant(name))
    rng = np.random.default_rng(3)
    evaluators = [m.F, m.dF_dx, m.remainder_coefficient, m.taylor_at(m.tau), m.M, m.hessians, m.b, m.R, m.q,
                  m.T, m.law_gain, m.law_offset, m.T_flow, m.dq_dx]
    checked = handed_over = 0
    for ev in evaluators:
        for prog in _programs(ev.fn):
            assert prog.kernel is not None
            for _ in range(120):
                c = rng.normal(size=ev.fn.n) * 10 ** rng.uniform(-3, 0.5)
                w = 10 ** rng.uniform(-12, 0.5, size=ev.fn.n) * (rng.random(ev.fn.n) < 0.9)
                compiled, python = _run_both(prog, (c - w).tolist(), (c + w).tolist())
                if compiled is None:
                    handed_over += 1
                    continue
                assert _same(compiled, python)
                checked += 1
    assert checked > 0.95 * (checked + handed_over)


def test_a_changed_program_is_detected():
    """The comparison can fail: one template constant off by 1e-12 (relative) changes the bounds."""
    fn = interval_function(sympy.Rational(1, 3) * x + y, (x, y))
    prog = _programs(fn)[0]
    code, tlo, thi, outputs = prog.kernel
    r = int(np.flatnonzero(~np.isnan(tlo))[0])
    bad = tlo.copy()
    bad[r] = bad[r] * (1 + 1e-12)
    lo, hi = [0.5, 0.25], [0.75, 0.5]
    changed = kernel.natural_program((code, bad, thi, outputs), lo, hi)
    assert not _same(changed, prog.run_python(lo, hi))
    assert _same(kernel.natural_program(prog.kernel, lo, hi), prog.run_python(lo, hi))


def test_the_kernel_can_be_switched_off():
    code = ("import verifiedrmpc.intervals.kernel as k, verifiedrmpc as vr, sympy; x = sympy.Symbol('x');"
            "f = vr.interval_function(sympy.sin(x), (x,)); f.natural_box([0.0], [1.0]);"
            "print(k.ENABLED, f._box.kernel is None)")
    env = dict(os.environ, VERIFIEDRMPC_KERNEL="0")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]


def test_the_cache_is_keyed_by_every_compiled_source(tmp_path, monkeypatch):
    """Numba checks a cached function against its own file only (numba#1833): a module's cache
    directory is named after a hash of every file its compiled code can come from, so an edit of a
    constant in a module the compiled code merely reads (here the reach tolerances) moves it."""
    import shutil

    from verifiedrmpc.intervals import jit
    root = jit._PACKAGE
    reach = os.path.join(root, "reach", "compiled.py")
    files = {os.path.relpath(f, root) for f in jit.source_files(reach)}
    for f in ("intervals/scalar.py", "intervals/kernel.py", "intervals/rounding.py", "intervals/jit.py",
              "reach/compiled.py", "reach/tolerances.py", "sets/rigor.py"):
        assert f in files, f
    assert "rmpc/compiled.py" not in files and "report/__init__.py" not in files
    copy = tmp_path / "verifiedrmpc"
    shutil.copytree(root, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(jit, "_PACKAGE", str(copy))
    copied = str(copy / "reach" / "compiled.py")
    kernel_file = str(copy / "intervals" / "kernel.py")
    before, kernel_before = jit.source_hash(copied), jit.source_hash(kernel_file)
    path = copy / "reach" / "tolerances.py"
    path.write_text(path.read_text().replace("PICARD_TIGHTEN = 2", "PICARD_TIGHTEN = 3"))
    edited = jit.source_hash(copied)
    assert edited != before and jit.source_hash(kernel_file) == kernel_before
    path = copy / "intervals" / "scalar.py"
    path.write_text(path.read_text().replace("FUZZ = 1e-8", "FUZZ = 2e-8"))
    kernel_edited = jit.source_hash(kernel_file)
    assert jit.source_hash(copied) != edited and kernel_edited != kernel_before
    (copy / "report" / "__init__.py").write_text("# not compiled code\n")
    assert jit.source_hash(kernel_file) == kernel_edited              # a file no compiled code comes from


def test_every_compiled_function_is_cached_under_its_module_key():
    from verifiedrmpc.intervals import jit
    from verifiedrmpc.reach import compiled as reach_compiled
    from verifiedrmpc.rmpc import compiled as rmpc_compiled
    for module, name in ((kernel, "run_natural"), (kernel, "fused_step"), (reach_compiled, "_chain"),
                         (reach_compiled, "_support_upper"), (rmpc_compiled, "_check_plan")):
        where = getattr(module, name)._cache.cache_path
        assert where.startswith(jit.cache_dir(module.__file__) + os.sep), (name, where)
        assert os.path.basename(jit.cache_dir(module.__file__)).endswith("-" + jit.source_hash(module.__file__))


def test_the_bit_pattern_steps_are_nextafter():
    """The compiled outward step (kernel.step_up / step_dn compiled) on 20,000 doubles of every
    magnitude, signed zeros, subnormals, ±inf, NaN, against math.nextafter."""
    from verifiedrmpc.intervals import jit
    rng = np.random.default_rng(9)
    xs = list(rng.normal(size=20000) * 10.0 ** rng.integers(-320, 308, 20000))
    xs += [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, -2.2250738585072014e-308, 1.0, -1.0,
           1.7976931348623157e308, -1.7976931348623157e308, math.inf, -math.inf]
    up = jit.compiled(kernel.step_up.py_func if hasattr(kernel.step_up, "py_func") else kernel.step_up)
    dn = jit.compiled(kernel.step_dn.py_func if hasattr(kernel.step_dn, "py_func") else kernel.step_dn)
    for x in xs:
        assert repr(up(x)) == repr(math.nextafter(x, math.inf)), x
        assert repr(dn(x)) == repr(math.nextafter(x, -math.inf)), x
    assert math.isnan(up(math.nan)) and math.isnan(dn(math.nan))


def test_a_failing_compiled_path_hands_over_with_a_warning(monkeypatch):
    """Compiled code that cannot be compiled or run: the interpreted code gives the result, the
    process switches the compiled paths off and says so once."""
    fn = interval_function(sympy.sin(x) * y, (x, y))
    prog = _programs(fn)[0]
    expected = prog.run_python([0.1, 0.2], [0.3, 0.4])

    def broken(*args):
        raise RuntimeError("no machine code")
    monkeypatch.setattr(kernel, "ENABLED", True)          # restored (on) after the test
    monkeypatch.setattr(kernel, "run_natural", broken)
    with pytest.warns(kernel.KernelWarning, match="natural_program"):
        assert prog.run([0.1, 0.2], [0.3, 0.4]) == expected
    assert not kernel.ENABLED
    assert prog.run([0.1, 0.2], [0.3, 0.4]) == expected   # no second warning (an error under pytest)
