"""Safe expression parser: a whitelist over Python's ``ast`` that builds SymPy objects directly.

Text from a plant file never reaches ``eval``, ``exec``, ``sympify`` or ``parse_expr``.
``ast.parse`` only parses (it executes nothing); every node kind outside the whitelist is
rejected, and SymPy objects are built by this module from the accepted nodes alone.

Accepted: numbers (decimal literals become exact rationals from their *text*), declared names
and ``pi``, ``+ - * / **``, unary ``+``/``-``, parentheses, and calls of the functions in
:data:`FUNCTIONS` with one positional argument.  Sizes are bounded (characters, nodes, depth,
exponents, digits) so that parsing and building take bounded time and memory.
"""

import ast
import keyword
import re
from fractions import Fraction

import sympy

from ..errors import ExpressionError

__all__ = [
    "FUNCTIONS",
    "parse_expression",
    "number_from_text",
    "validate_identifier",
    "MAX_EXPRESSION_CHARS",
    "MAX_EXPRESSION_NODES",
    "MAX_EXPONENT",
]

#: Function names a plant expression may call, and the SymPy function each builds.
FUNCTIONS = {
    "sin": sympy.sin,
    "cos": sympy.cos,
    "tan": sympy.tan,
    "exp": sympy.exp,
    "log": sympy.log,
    "sqrt": sympy.sqrt,
    "sinh": sympy.sinh,
    "cosh": sympy.cosh,
    "tanh": sympy.tanh,
    "asin": sympy.asin,
    "acos": sympy.acos,
    "atan": sympy.atan,
    "abs": sympy.Abs,
}

#: Names that are reserved and cannot be declared as states, inputs or parameters.
RESERVED = frozenset(FUNCTIONS) | {"pi"}

MAX_EXPRESSION_CHARS = 2000
MAX_EXPRESSION_NODES = 400
MAX_EXPRESSION_DEPTH = 100
#: Largest |numerator| and denominator of a power's exponent.
MAX_EXPONENT = 64
#: Largest number of digits in one numeric literal.
MAX_LITERAL_DIGITS = 60
#: Largest bit length of a numeric constant built by ``**`` on numbers.
MAX_CONSTANT_BITS = 4096

_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def validate_identifier(name):
    """Return ``name`` if it may be declared (state, input, parameter); else raise."""
    if not isinstance(name, str):
        raise ExpressionError(f"expected a name (string), found {type(name).__name__}")
    if not _IDENTIFIER.match(name):
        raise ExpressionError(f"expected an identifier like 'x1', found {name!r}")
    if keyword.iskeyword(name) or name in RESERVED:
        raise ExpressionError(f"expected a name that is not reserved (function names and pi), found {name!r}, which is reserved")
    if len(name) > 64:
        raise ExpressionError(f"expected a name of at most 64 characters, found {len(name)}")
    return name


def number_from_text(text):
    """Exact SymPy rational of a decimal or integer literal's text (``'0.1'`` -> ``1/10``)."""
    clean = text.replace("_", "").strip()
    digits = sum(ch.isdigit() for ch in clean)
    if digits > MAX_LITERAL_DIGITS:
        raise ExpressionError(f"number literal has {digits} digits, at most {MAX_LITERAL_DIGITS} allowed")
    low = clean.lower()
    if low.startswith(("0x", "0o", "0b")):
        return sympy.Integer(int(clean, 0))
    if "e" in low:
        mantissa, _, exponent = low.partition("e")
        if abs(int(exponent)) > 400:
            raise ExpressionError(f"number literal {text!r} is out of range (exponent beyond 400)")
    try:
        frac = Fraction(clean)
    except (ValueError, ZeroDivisionError) as exc:
        raise ExpressionError(f"not a finite number: {text!r}") from exc
    return sympy.Rational(frac.numerator, frac.denominator)


def _bits(r):
    r = sympy.Rational(r)
    return max(abs(int(r.p)).bit_length(), int(r.q).bit_length())


class _Builder:
    def __init__(self, text, names):
        self.text = text
        self.names = names
        self.nodes = 0

    def build(self, node, depth=0):
        self.nodes += 1
        if self.nodes > MAX_EXPRESSION_NODES:
            raise ExpressionError(f"expression too large: more than {MAX_EXPRESSION_NODES} syntax nodes")
        if depth > MAX_EXPRESSION_DEPTH:
            raise ExpressionError(f"expression nested too deeply: more than {MAX_EXPRESSION_DEPTH} levels")
        method = getattr(self, "_" + type(node).__name__, None)
        if method is None:
            raise ExpressionError(f"{_describe(node)} is not allowed (expected {_GRAMMAR})")
        return method(node, depth + 1)

    def _Expression(self, node, depth):
        return self.build(node.body, depth)

    def _Constant(self, node, depth):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ExpressionError(f"expected a real number, found literal {value!r}, which is not a real number")
        segment = ast.get_source_segment(self.text, node)
        if segment is None:
            raise ExpressionError(f"cannot read the text of literal {value!r}")
        if value != value or value in (float("inf"), float("-inf")):
            raise ExpressionError(f"expected a finite number, found non-finite number {segment!r}")
        return number_from_text(segment)

    def _Name(self, node, depth):
        if node.id == "pi":
            return sympy.pi
        if node.id in self.names:
            return self.names[node.id]
        if node.id in FUNCTIONS:
            raise ExpressionError(f"function {node.id!r} used without a call (expected {node.id}(...))")
        raise ExpressionError(f"unknown name {node.id!r} (expected {_known_names(self.names)})")

    def _UnaryOp(self, node, depth):
        operand = self.build(node.operand, depth)
        if isinstance(node.op, ast.USub):
            return -operand
        if isinstance(node.op, ast.UAdd):
            return operand
        raise ExpressionError(f"operator {_OPERATOR_NAMES.get(type(node.op), type(node.op).__name__)} is not allowed "
                              "(expected unary + or -)")

    def _BinOp(self, node, depth):
        op = type(node.op)
        if op not in (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow):
            hint = " (powers are written **, e.g. x1**3)" if op is ast.BitXor else ""
            raise ExpressionError(f"operator {_OPERATOR_NAMES.get(op, op.__name__)} is not allowed{hint} "
                                  f"(expected one of {_OPERATORS})")
        left = self.build(node.left, depth)
        right = self.build(node.right, depth)
        if op is ast.Add:
            return left + right
        if op is ast.Sub:
            return left - right
        if op is ast.Mult:
            return left * right
        if op is ast.Div:
            if right == 0:
                raise ExpressionError(f"expected a non-zero divisor, found division by zero in {_text(left)}/{_text(right)}")
            return left / right
        return self._power(left, right)

    def _power(self, base, exponent):
        if not exponent.is_Rational:
            raise ExpressionError(f"exponent must be a rational constant, found {exponent}")
        p, q = int(exponent.p), int(exponent.q)
        if abs(p) > MAX_EXPONENT or q > MAX_EXPONENT:
            raise ExpressionError(f"exponent {exponent} too large: numerator and denominator at most {MAX_EXPONENT}")
        # A rational base is folded by SymPy, so its size is bounded here; any other base (a
        # constant built from pi or functions, or an expression) stays symbolic, bounded by the
        # node count.
        if base.is_Rational:
            if base == 0 and p < 0:
                raise ExpressionError(f"expected a non-zero base for the negative power {exponent}, found zero raised to a negative power")
            if _bits(base) * abs(p) > MAX_CONSTANT_BITS:
                raise ExpressionError(f"number too large: {base}**{exponent} exceeds {MAX_CONSTANT_BITS} bits")
        return base ** exponent

    def _Call(self, node, depth):
        if not isinstance(node.func, ast.Name):
            raise ExpressionError(f"expected a call of one of {', '.join(sorted(FUNCTIONS))}, found a call of "
                                  f"{_describe(node.func)}, which cannot be called")
        name = node.func.id
        if name not in FUNCTIONS:
            raise ExpressionError(f"unknown function {name!r} (expected one of {', '.join(sorted(FUNCTIONS))})")
        if node.keywords or len(node.args) != 1 or isinstance(node.args[0], ast.Starred):
            raise ExpressionError(f"function {name!r} takes exactly one positional argument, found {len(node.args)} positional and {len(node.keywords)} keyword")
        return FUNCTIONS[name](self.build(node.args[0], depth))


_OPERATOR_NAMES = {
    ast.FloorDiv: "//", ast.Mod: "%", ast.MatMult: "@", ast.BitAnd: "&", ast.BitOr: "|",
    ast.BitXor: "^", ast.LShift: "<<", ast.RShift: ">>", ast.Invert: "~", ast.Not: "not",
}
_OPERATORS = "+ - * / **"
_GRAMMAR = f"numbers, declared names, pi, {_OPERATORS}, parentheses and calls of {', '.join(sorted(FUNCTIONS))}"
#: At most this many names are listed in an "unknown name" message.
_MAX_LISTED_NAMES = 20


def _known_names(names):
    listed = sorted(names)
    shown = ", ".join(listed[:_MAX_LISTED_NAMES]) + (", ..." if len(listed) > _MAX_LISTED_NAMES else "")
    return f"one of {shown} or pi" if listed else "a number or pi (no names are declared here)"

_DESCRIPTIONS = {
    "Attribute": "attribute access", "Subscript": "subscript", "Lambda": "lambda",
    "JoinedStr": "f-string", "FormattedValue": "f-string", "Compare": "comparison",
    "BoolOp": "boolean operator", "IfExp": "conditional expression", "List": "list",
    "Tuple": "tuple", "Dict": "dict", "Set": "set", "ListComp": "comprehension",
    "GeneratorExp": "comprehension", "SetComp": "comprehension", "DictComp": "comprehension",
    "NamedExpr": "assignment expression", "Starred": "starred argument", "Await": "await",
    "Yield": "yield", "YieldFrom": "yield", "Slice": "slice",
}


def _text(e):
    return str(e) if len(str(e)) <= 40 else str(e)[:37] + "..."


def _describe(node):
    kind = type(node).__name__
    return _DESCRIPTIONS.get(kind, f"syntax {kind!r}")


def parse_expression(text, names):
    """Parse one expression into SymPy.

    Parameters
    ----------
    text : str or int or float or decimal.Decimal
        The expression's text; TOML numbers are accepted and converted from their text.
    names : dict
        Map from each allowed name (states, inputs, earlier parameters) to its SymPy value.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ExpressionError
        For anything outside the whitelist, with a message saying what was found.
    """
    if isinstance(text, bool):
        raise ExpressionError(f"expected a number or an expression string, found boolean {text}")
    if isinstance(text, int):
        if abs(text).bit_length() > 200:
            raise ExpressionError(f"integer too large: expected at most 200 bits, found {abs(text).bit_length()}")
        return sympy.Integer(text)
    if type(text).__name__ == "Decimal":
        if not text.is_finite():
            raise ExpressionError(f"expected a finite number, found non-finite number {text}")
        return number_from_text(str(text))
    if isinstance(text, float):
        if text != text or text in (float("inf"), float("-inf")):
            raise ExpressionError(f"expected a finite number, found non-finite number {text}")
        return number_from_text(repr(text))
    if not isinstance(text, str):
        raise ExpressionError(f"expected a number or an expression string, found {type(text).__name__}")
    if len(text) > MAX_EXPRESSION_CHARS:
        raise ExpressionError(f"expression too long: {len(text)} characters, at most {MAX_EXPRESSION_CHARS}")
    if not text.strip():
        raise ExpressionError("expected an expression, found an empty expression")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"syntax error in {text!r}: {exc.msg}") from None
    except (ValueError, RecursionError, MemoryError) as exc:
        raise ExpressionError(f"cannot parse {text!r}: {type(exc).__name__}") from None
    builder = _Builder(text.strip(), names)
    try:
        return builder.build(tree)
    except RecursionError:
        raise ExpressionError("expression nested too deeply") from None
