"""Numba support for every compiled module of the package: the decorators and the on-disk cache.

Two decorators:

* :func:`jitable` marks a function that runs interpreted when called from Python and is compiled
  into any compiled function that calls it (``numba.extending.register_jitable``): the scalar
  interval operations of :mod:`.scalar` are written once this way.
* :func:`compiled` compiles an entry point (``numba.njit``, no ``fastmath``: IEEE 754 binary64,
  round to nearest, no contraction of ``a * b + c`` into a fused multiply-add), cached on disk.

Without Numba both return the function unchanged (everything then runs interpreted).

The outward step :data:`.rounding.step` (``math.nextafter``) is replaced in compiled code by a
bit-pattern step: Numba's own ``math.nextafter`` is a call into the C library, several times
slower than the two comparisons and one integer increment below, and gives the same double.

The cache directory
-------------------
Numba checks a cached function against its own source file only: an edit of a function it
calls, or of a constant it reads, in another file leaves a stale machine code in use (numba
issue #1833).  The cache of a module's compiled functions therefore lives in a directory named
after a hash of every file they can come from -- the module itself and every module of the
package it imports from, transitively (:func:`source_files`), and this file -- so that an edit
of any of them starts from an empty cache.  The directory is given to Numba while a function is
decorated (Numba fixes a function's cache location then) and Numba's setting is restored right
after, so other code of the process keeps its own cache location.  It is ``NUMBA_CACHE_DIR`` (if
set) or the package's ``__pycache__``, then ``numba-<module>-<hash>`` (:func:`cache_dir`).
"""

import ast
import functools
import glob
import hashlib
import os

from .rounding import step

try:                                   # pragma: no cover - exercised by the installation
    import numba
except ImportError:                    # pragma: no cover
    numba = None

__all__ = ["numba", "jitable", "compiled", "compiled_twin", "source_files", "source_hash", "cache_dir",
           "cache_is_warm"]

_PACKAGE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _imports(path):
    """The package's module files that the module at ``path`` imports from (relative imports)."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), filename=path)
    here = os.path.dirname(path)
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.ImportFrom) or node.level == 0:
            continue
        base = here
        for _ in range(node.level - 1):
            base = os.path.dirname(base)
        if node.module:
            base = os.path.join(base, *node.module.split("."))
        candidates = [base + ".py", os.path.join(base, "__init__.py")]
        candidates += [os.path.join(base, alias.name + ".py") for alias in node.names]
        found.extend(c for c in candidates if os.path.isfile(c))
    return found


def source_files(path):
    """Every file the compiled code of the module at ``path`` can come from: the module and,
    transitively, the package's modules it imports from, and this file (sorted absolute paths)."""
    todo = [os.path.abspath(path), os.path.abspath(__file__)]
    seen = set()
    while todo:
        p = os.path.normpath(todo.pop())
        if p in seen or not p.startswith(_PACKAGE + os.sep):
            continue
        seen.add(p)
        todo.extend(_imports(p))
    return sorted(seen)


def source_hash(path):
    """SHA-256 (hex, first 16 digits) of the Numba version and of the contents of the
    :func:`source_files` of ``path``."""
    digest = hashlib.sha256((numba.__version__ if numba is not None else "").encode())
    for p in source_files(path):
        digest.update(os.path.relpath(p, _PACKAGE).encode() + b"\0")
        with open(p, "rb") as f:
            digest.update(f.read())
        digest.update(b"\0")
    return digest.hexdigest()[:16]


@functools.lru_cache(maxsize=None)
def cache_dir(path):
    """Where the compiled functions of the module at ``path`` are cached (``numba-<module>-<hash>``;
    the directories of earlier versions are left in place)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(_PACKAGE, "__pycache__")
    module = os.path.splitext(os.path.relpath(os.path.abspath(path), _PACKAGE))[0].replace(os.sep, ".")
    return os.path.join(base, f"numba-{module}-{source_hash(path)}")


_USED = set()                          # the cache directories of the functions compiled so far


def cache_is_warm():
    """Whether the cache directories of every compiled function decorated so far already hold
    compiled code (False: their first calls compile, the first run after an installation or an
    edit)."""
    if numba is None:
        return True
    return all(glob.glob(os.path.join(d, "**", "*.nbi"), recursive=True) for d in _USED)


if numba is not None:
    from numba.core import types as _types
    from numba.extending import intrinsic as _intrinsic
    from numba.extending import overload as _overload
    from numba.extending import register_jitable as _register_jitable

    @_intrinsic
    def _bits(typingctx, x):
        """The IEEE 754 bit pattern of a double, as an int64 (an LLVM bitcast)."""
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(_types.int64))
        return _types.int64(_types.float64), codegen

    @_intrinsic
    def _double(typingctx, x):
        """The double with the bit pattern ``x`` (an LLVM bitcast)."""
        def codegen(context, builder, signature, args):
            return builder.bitcast(args[0], context.get_value_type(_types.float64))
        return _types.float64(_types.int64), codegen

    def _bit_step(x, toward):
        """``nextafter(x, toward)`` by the bit pattern: the doubles of one sign are ordered as
        their patterns, so the neighbour away from zero is pattern + 1, toward zero pattern - 1."""
        if x != x or x == toward:
            return x
        if toward != toward:
            return toward
        if x == 0.0:
            return 5e-324 if toward > 0.0 else -5e-324
        b = _bits(x)
        if (toward > x) == (x > 0.0):
            return _double(b + 1)
        return _double(b - 1)

    @_overload(step)
    def _step_compiled(x, toward):
        return _bit_step

    def jitable(fn=None, *, inline=False):
        if fn is None:
            return lambda f: jitable(f, inline=inline)
        return _register_jitable(inline="always")(fn) if inline else _register_jitable(fn)

    def compiled_twin(twin):
        def register(fn):
            @_overload(fn)
            def _typed(x):
                return twin
            return fn
        return register

    def compiled(fn):
        where = cache_dir(fn.__code__.co_filename)
        _USED.add(where)
        old = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = where
        try:
            return numba.njit(cache=True, fastmath=False, nogil=True)(fn)
        finally:
            numba.config.CACHE_DIR = old
else:                                  # pragma: no cover - everything runs interpreted
    def jitable(fn=None, *, inline=False):
        return fn if fn is not None else (lambda f: f)

    def compiled_twin(twin):
        def register(fn):
            return fn
        return register

    def compiled(fn):
        return fn

jitable.__doc__ = """A function that runs interpreted from Python and compiled inside compiled code
(``@jitable(inline=True)``: inlined into its callers by Numba itself, for a small function that
only composes others)."""
compiled.__doc__ = """A compiled entry point (Numba, cached in the :func:`cache_dir` of its module)."""
compiled_twin.__doc__ = """``@compiled_twin(twin)`` on a one-argument function: it runs interpreted as written, and
compiled code calls ``twin`` in its place (for what CPython and Numba do differently, such as an
OverflowError of ``math.exp``, which Numba's ``math.exp`` does not raise)."""
