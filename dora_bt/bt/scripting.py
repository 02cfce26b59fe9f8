"""BehaviorTree.CPP's scripting language, parsed once and evaluated against a blackboard.

The language is the one of BehaviorTree.CPP 4.8.2 (``scripting/operators.hpp``, a lexy grammar):
used by ``<Script code>``, ``<ScriptCondition code>``, ``<Precondition if>`` and the ``_skipIf``,
``_failureIf``, ``_successIf``, ``_while``, ``_onSuccess``, ``_onFailure``, ``_onHalted``, ``_post``
attributes.  A script is one or more expressions separated by ``;``; its value is the last one's.

Literals
    ``42``, ``+42``, ``0x2A`` (64-bit integers), ``1.5``, ``2e3``, ``1.5e-3`` (doubles),
    ``'text'`` / ``"text"`` (ASCII only, no escapes), ``true`` / ``false`` (the integers 1 / 0:
    BehaviorTree.CPP has no boolean type in scripts).  ``-3`` is the negation of ``3``, a double.
Names
    blackboard entries (``[A-Za-z_@]`` then letters, digits, ``_``; Unicode identifiers too);
    ``@name`` is the root blackboard's entry (the :class:`Environment` resolves it).  A name found
    in the environment's ``enums`` reads as that enum's value (a double), before the blackboard.
Operators, loosest first
    ``:=`` (create or assign) ``=`` (assign an existing entry) ``+= -= *= /=`` — not chainable;
    ``c ? a : b`` — not chainable; ``&&`` ``||`` (same level, left to right, both sides always
    evaluated); ``== != < <= > >=`` (chainable: ``a < b < c``); then exactly one *group* per
    expression: math ``+ - * /`` and prefix ``-``, or bitwise ``| ^ &`` and prefix ``~ !``, or
    string ``..``.  Mixing groups in one expression needs parentheses, even across a comparison:
    ``a + 1 == b & 2`` is a syntax error, ``(a + 1) == (b & 2)`` is fine.

Values are Python ``int`` (BehaviorTree.CPP's int64), ``float`` (double), ``str`` and ``bool`` (a
bool read from the blackboard behaves as the integer 0/1, as a C++ ``bool`` does in an ``Any``).
Arithmetic, bitwise and logic operators, comparisons and ``!``/``~``/unary ``-`` always give a
float (``1.0``/``0.0`` for truth values); literals, ``?:``, reading an entry and assignments
(whose value is what the entry then holds) keep the type.
``==``/``!=`` on numbers allow a difference up to FLT_EPSILON.  A string meets a number (in a
comparison, or assigned to a numeric entry) by conversion: ``'true'``/``'false'``, an enum name,
or the leading number of the string as C's ``strtod`` reads it.  ``None`` is an empty entry.

Where this module deliberately differs from BehaviorTree.CPP 4.8.2 (each is marked in the code):

* ``+ -`` and ``* /`` associate left to right.  4.8.2 computes ``10 - 3 - 2`` as ``10 - (3 - 2)``
  through a clash in lexy's operator tables; upstream fixed it (issue #1029, PR #1069).
* Assigning a string to a numeric entry keeps the entry's type (``n = '7'`` on an int stores
  ``7``), as BehaviorTree.CPP does for typed entries; its untyped entries would turn into doubles.
* Compound assignment with a right side that is neither number nor string raises instead of
  silently doing nothing; ``~`` of NaN raises instead of reading an undefined C++ cast.
* A failing ``x := expr`` does not leave an empty ``x`` behind.
* The empty script is a syntax error (BehaviorTree.CPP's ``<Script code="">`` accidentally
  accepts it as a no-op while rejecting ``code=" "``; callers may special-case ``""``).
* Parentheses (and ``?`` ``:`` middles) nest at most 200 deep, to keep Python's stack safe.
* Error messages are worded for people, not copied from BehaviorTree.CPP.

Everything else, accidental or not, follows 4.8.2: no short-circuit in ``&&``/``||``; ``2 && 1``
and ``-1 && 1`` raise (only 0 and 1 are integer booleans, and no negative number is one); ``'1' ? a : b`` reads the string as a number and
``'x' ? a : b`` raises; ``1 .. 2`` is empty; ``true_flag`` cannot be a name (it reads as
``true`` followed by ``_flag``); a single expression holds at most 256 operators.
"""

from __future__ import annotations

import math
import numbers
import operator
import re
from collections.abc import Mapping
from typing import Any, Callable, Protocol

from dora_bt.errors import DoraError

__all__ = [
    "DictEnvironment",
    "Environment",
    "Script",
    "ScriptError",
    "ScriptRuntimeError",
    "ScriptSyntaxError",
    "parse_script",
    "truthy",
]


# -- errors ----------------------------------------------------------------------------


class ScriptError(DoraError):
    """Root of the errors of the scripting language."""


class ScriptSyntaxError(ScriptError):
    """A script that does not parse; ``offset`` (0-based) and ``line``/``column`` (1-based) point at
    the character where BehaviorTree.CPP's parser reports the error."""

    def __init__(self, source: str, message: str, offset: int):
        self.source, self.message, self.offset = source, message, offset
        self.line = source.count("\n", 0, offset) + 1
        self.column = offset - (source.rfind("\n", 0, offset) + 1) + 1
        super().__init__(f"{message} at line {self.line}, column {self.column}")


class ScriptRuntimeError(ScriptError):
    """A script that fails while running (unknown entry, mismatched types, ...).

    ``source`` is filled in by :meth:`Script.evaluate`; ``str()`` is one line.
    """

    def __init__(self, message: str, source: str | None = None):
        self.message, self.source = message, source
        super().__init__(message)

    def __str__(self) -> str:
        if self.source is None:
            return self.message
        return f"{self.message} in script [{' '.join(self.source.split())}]"


# -- environments ----------------------------------------------------------------------


class Environment(Protocol):
    """What a script reads and writes: a node's blackboard scope.

    ``get`` raises KeyError for a missing entry; an entry that exists but holds no value yet
    (declared, empty) either raises KeyError from ``get`` while ``contains`` is True, or has
    ``get`` return None.  Reading an empty entry is allowed (``a := b`` fails only because the
    value is empty); using it in an operator raises "not initialized", as in BehaviorTree.CPP.
    Names may start with ``@`` (the root blackboard): resolving that is the environment's job.
    ``enums`` (scripting enums, name -> int) is optional; without it there are none.
    """

    enums: Mapping[str, int]  # optional attribute

    def get(self, name: str) -> Any: ...

    def contains(self, name: str) -> bool: ...

    def set(self, name: str, value: Any) -> None: ...


class DictEnvironment:
    """An :class:`Environment` over one dict, the root scope: ``@x`` and ``x`` are the same entry.

    A key mapped to None is an entry declared but still empty.
    """

    def __init__(self, values: dict | None = None, enums: Mapping[str, int] | None = None):
        self.values: dict = {} if values is None else values
        self.enums: Mapping[str, int] = {} if enums is None else enums

    @staticmethod
    def _key(name: str) -> str:
        return name[1:] if name.startswith("@") else name

    def get(self, name: str) -> Any:
        return self.values[self._key(name)]

    def contains(self, name: str) -> bool:
        return self._key(name) in self.values

    def set(self, name: str, value: Any) -> None:
        self.values[self._key(name)] = value

    def __repr__(self) -> str:
        return f"DictEnvironment({self.values!r})"


# -- values: BehaviorTree.CPP's Any --------------------------------------------------------

_FLT_EPSILON = 1.1920928955078125e-07  # IsSame<double> compares with float's epsilon
_MAX_EXACT = 2**53 - 1  # the largest integer Any converts to double without a precision error
_TWO63 = 2.0**63
_DBL_MIN = 2.2250738585072014e-308
_NEG_NAN = -math.nan  # what x86 gives for 0.0 / 0.0 (BehaviorTree.CPP prints it "-nan")


def _type_name(value: Any) -> str:
    if value is None:
        return "empty"
    return type(value).__name__


def _number(value: Any) -> int | float | None:
    """The value as int/float when BehaviorTree.CPP's ``Any::isNumber`` holds, else None."""
    t = type(value)
    if t is float or t is int or t is bool:
        return value
    if value is None or isinstance(value, str):
        return None
    # numpy scalars and friends, which nodes may well write to the blackboard
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    return None


def _to_double(n: int | float) -> float:
    """``Any::cast<double>`` of a number: exact for integers up to 2**53 - 1, an error beyond."""
    if type(n) is float:
        return n
    if -_MAX_EXACT <= n <= _MAX_EXACT:
        return float(n)
    raise ScriptRuntimeError(f"loss of precision converting the integer {n} to floating point")


def _to_int64(n: int | float, what: str) -> int:
    """``Any::cast<int64_t>`` of a number: doubles must be whole and in range."""
    if type(n) is not float:
        return int(n)
    if n.is_integer() and -_TWO63 <= n < _TWO63:
        return int(n)
    raise ScriptRuntimeError(f"{what}: {n!r} is not an integer")


def _format_double(f: float) -> str:
    """``std::to_string(double)``: printf's ``%f``, with glibc's sign on NaN."""
    if f != f:
        return "-nan" if math.copysign(1.0, f) < 0 else "nan"
    return "%f" % f


def _to_string(value: Any) -> str:
    """``Any::cast<std::string>``."""
    if isinstance(value, str):
        return value
    n = _number(value)
    if n is None:
        raise ScriptRuntimeError(f"cannot convert a {_type_name(value)} to a string")
    if type(n) is float:
        return _format_double(n)
    return str(int(n))


_STRTOD = re.compile(
    r"""[ \t\n\v\f\r]*
    (?P<sign>[+-]?)
    (?:
        (?P<hex>0x(?:[0-9a-f]+(?:\.[0-9a-f]*)?|\.[0-9a-f]+)(?:p[+-]?[0-9]+)?)
      | (?P<dec>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:e[+-]?[0-9]+)?)
      | (?P<inf>inf(?:inity)?)
      | (?P<nan>nan(?:\([0-9a-z_]*\))?)
    )""",
    re.VERBOSE | re.IGNORECASE,
)


def _strtod(text: str) -> float:
    """``std::stod``: the longest number at the start (after blanks) or an error, like glibc's
    strtod, whose ERANGE (overflow, underflow, subnormals) std::stod also turns into an error."""
    m = _STRTOD.match(text)
    if m is None:
        raise ScriptRuntimeError(f"cannot convert the string {text!r} to a number")
    sign = m["sign"]
    if m["inf"]:
        return float(sign + "inf")
    if m["nan"]:
        return float(sign + "nan")
    if m["hex"]:
        mantissa = m["hex"][2:].lower().split("p")[0]
        value = float.fromhex(sign + m["hex"])
        nonzero = mantissa.strip("0.") != ""
    else:
        mantissa = m["dec"].lower().split("e")[0]
        value = float(sign + m["dec"])
        nonzero = mantissa.strip("0.") != ""
    if math.isinf(value) or (nonzero and abs(value) < _DBL_MIN):
        raise ScriptRuntimeError(f"the string {text!r} is out of the range of a double")
    return value


def _string_to_double(text: str, enums: Mapping[str, int] | None) -> float:
    """``StringToDouble``: a string meeting a number reads 'true', 'false' and enum names too."""
    if text == "true":
        return 1.0
    if text == "false":
        return 0.0
    if enums and text in enums:
        return float(enums[text])
    return _strtod(text)


def _not_initialized(side: str, op: str) -> ScriptRuntimeError:
    return ScriptRuntimeError(f"the {side} operand of the operator [{op}] is not initialized")


def _cast_bool(n: int | float) -> bool | None:
    """``Any::cast<bool>`` of a number, None where it throws: a negative number never converts
    (bool is unsigned to SafeAny), a double truncates (NaN is true), an integer must be 0 or 1."""
    if n < 0:
        return None
    if type(n) is float:
        return n != 0.0
    if n == 0 or n == 1:
        return bool(n)
    return None


def _logic_bool(n: int | float) -> bool:
    b = _cast_bool(n)
    if b is None:
        raise ScriptRuntimeError(f"logic operators take booleans; {n!r} is not one")
    return b


def truthy(value: Any) -> bool:
    """``Any::cast<bool>`` of a script's value, as ScriptCondition and the ``_skipIf`` family use it.

    Non-negative doubles are true when non-zero (NaN included); integers must be 0 or 1; negative
    numbers, strings, empty values and other objects raise ScriptRuntimeError, as they throw in
    BehaviorTree.CPP.
    """
    if value is None:
        raise ScriptRuntimeError("the script's result is empty, not a boolean")
    if isinstance(value, str):
        raise ScriptRuntimeError(f"the script's result is the string {value!r}, not a boolean")
    n = _number(value)
    if n is None:
        raise ScriptRuntimeError(f"the script's result is a {_type_name(value)}, not a boolean")
    b = _cast_bool(n)
    if b is None:
        raise ScriptRuntimeError(f"the script's result {n!r} is not a boolean (negative, or an integer not 0 or 1)")
    return b


def _div(x: float, y: float) -> float:
    if y == 0.0:  # IEEE 754 division, which Python refuses to do
        if x != x:
            return x
        if x == 0.0:
            return _NEG_NAN
        return math.copysign(math.inf, x) * math.copysign(1.0, y)
    return x / y


_MATH = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": _div}


def _binary(op: str, a: Any, b: Any) -> Any:
    """``ExprBinaryArithmetic::evaluate`` (both operands already evaluated: no short-circuit)."""
    if a is None:
        raise _not_initialized("left", op)
    if b is None:
        raise _not_initialized("right", op)
    na, nb = _number(a), _number(b)
    if na is not None and nb is not None:
        x, y = _to_double(na), _to_double(nb)
        f = _MATH.get(op)
        if f is not None:
            return f(x, y)
        if op == "&" or op == "|" or op == "^":
            what = f"bitwise operator [{op}]"
            i, j = _to_int64(na, what), _to_int64(nb, what)
            return float(i & j if op == "&" else i | j if op == "|" else i ^ j)
        if op == "&&":
            return float(_logic_bool(na) & _logic_bool(nb))
        if op == "||":
            return float(_logic_bool(na) | _logic_bool(nb))
        return None  # '..' of two numbers: BehaviorTree.CPP falls through to an empty Any
    sa, sb = isinstance(a, str), isinstance(b, str)
    if op == "+" and sa and sb:
        return a + b
    if op == ".." and ((sa and (sb or nb is not None)) or (sb and na is not None)):
        return _to_string(a) + _to_string(b)
    raise ScriptRuntimeError(f"the operator [{op}] cannot take a {_type_name(a)} and a {_type_name(b)}")


def _unary(op: str, v: Any) -> float:
    n = _number(v)
    if n is None:
        if v is None:
            raise _not_initialized("right", op)
        raise ScriptRuntimeError(f"the operator [{op}] cannot take a {_type_name(v)}")
    d = _to_double(n)
    if op == "-":
        return -d
    if op == "!":
        return 0.0 if d else 1.0
    # '~': BehaviorTree.CPP truncates the double toward zero; NaN is refused here, on purpose
    if not -_TWO63 <= d < _TWO63:
        raise ScriptRuntimeError(f"the number {d!r} is out of range for the operator [~]")
    return float(~int(d))


def _compare(op: str, a: Any, b: Any, enums: Mapping[str, int] | None) -> bool:
    """One link of ``ExprComparison``: numbers as doubles, strings as strings, a string meeting a
    number converted by ``StringToDouble``."""
    if a is None:
        raise _not_initialized("left", op)
    if b is None:
        raise _not_initialized("right", op)
    na, nb = _number(a), _number(b)
    if na is not None and nb is not None:
        x, y = _to_double(na), _to_double(nb)
    elif isinstance(a, str) and isinstance(b, str):
        x, y = a, b
    elif isinstance(a, str) and nb is not None:
        x, y = _string_to_double(a, enums), _to_double(nb)
    elif na is not None and isinstance(b, str):
        x, y = _to_double(na), _string_to_double(b, enums)
    else:
        raise ScriptRuntimeError(f"cannot compare a {_type_name(a)} with a {_type_name(b)} [{op}]")
    # The negated forms are BehaviorTree.CPP's (they make NaN < 1 true), kept on purpose.
    if op == "==":
        return abs(x - y) <= _FLT_EPSILON if type(x) is float else x == y
    if op == "!=":
        return not (abs(x - y) <= _FLT_EPSILON if type(x) is float else x == y)
    if op == "<":
        return not x >= y
    if op == ">":
        return not x <= y
    if op == "<=":
        return not x > y
    return not x < y


def _condition(v: Any) -> bool:
    """``ExprIf``'s test: ``v.cast<double>() != 0``.  Its string branch can never match (it tests
    the type SimpleString, but strings are tagged std::string), so a string is read as a plain
    number: '1' is true, '' and 'yes' raise.  Accidental, matched."""
    if isinstance(v, str):
        return _strtod(v) != 0.0
    n = _number(v)
    if n is None:
        raise ScriptRuntimeError(f"the condition of [?:] is a {_type_name(v)}, not a number")
    return _to_double(n) != 0.0


def _store_number(name: str, dst: Any, n: int | float) -> Any:
    """``Any::copyInto`` of a number into the numeric entry ``dst``: the entry keeps its type."""
    if type(dst) is float or not isinstance(_number(dst), int):
        return _to_double(n)
    i = _to_int64(n, f"cannot store it in the integer entry [{name}]")
    if type(dst) is bool and (i == 0 or i == 1):
        return bool(i)
    return i  # BehaviorTree.CPP would keep a 2 tagged as bool; Python can't, so the entry becomes int


def _assigned(name: str, dst: Any, value: Any, enums: Mapping[str, int] | None) -> Any:
    """The value ``:=``/``=`` stores into the entry holding ``dst``."""
    if dst is None:
        return value
    if isinstance(value, str):
        if isinstance(dst, str):
            return value
        if _number(dst) is not None:
            # Deliberate: converted and stored in the entry's type, as for BehaviorTree.CPP's typed
            # entries; its untyped ones would become a double.
            return _store_number(name, dst, _string_to_double(value, enums))
        raise ScriptRuntimeError(f"cannot assign a string to the entry [{name}], which holds a {_type_name(dst)}")
    n = _number(value)
    if n is not None and _number(dst) is not None:
        return _store_number(name, dst, n)
    if n is None and _number(dst) is None and not isinstance(dst, str) and isinstance(value, type(dst)):
        return value
    raise ScriptRuntimeError(
        f"cannot assign a {_type_name(value)} to the entry [{name}], which holds a {_type_name(dst)}"
    )


def _compound(op: str, name: str, dst: Any, value: Any) -> Any:
    """The value ``+= -= *= /=`` stores into the entry holding ``dst``."""
    if dst is None:
        raise _not_initialized("left", op)
    n = _number(value)
    if n is not None:
        d = _number(dst)
        if d is None:
            raise ScriptRuntimeError(f"[{op}] needs a numeric entry; [{name}] holds a {_type_name(dst)}")
        return _store_number(name, dst, _MATH[op[0]](_to_double(d), _to_double(n)))
    if isinstance(value, str):
        if op != "+=":
            raise ScriptRuntimeError(f"the operator [{op}] is not supported for strings")
        if isinstance(dst, str):
            return dst + value
        raise ScriptRuntimeError(f"cannot append a string to the entry [{name}], which holds a {_type_name(dst)}")
    # Deliberate: BehaviorTree.CPP silently leaves the entry unchanged here.
    raise ScriptRuntimeError(f"the operator [{op}] cannot take a {_type_name(value)}")


# -- syntax tree ---------------------------------------------------------------------------


class _Node:
    __slots__ = ()


class _Literal(_Node):
    __slots__ = ("value",)

    def __init__(self, value):
        self.value = value


class _Name(_Node):
    __slots__ = ("name",)

    def __init__(self, name):
        self.name = name


class _Unary(_Node):
    __slots__ = ("op", "operand")

    def __init__(self, op, operand):
        self.op, self.operand = op, operand


class _Binary(_Node):
    __slots__ = ("op", "lhs", "rhs")

    def __init__(self, op, lhs, rhs):
        self.op, self.lhs, self.rhs = op, lhs, rhs


class _Comparison(_Node):
    __slots__ = ("ops", "operands")

    def __init__(self, ops, operands):
        self.ops, self.operands = ops, operands


class _If(_Node):
    __slots__ = ("condition", "then", "otherwise")

    def __init__(self, condition, then, otherwise):
        self.condition, self.then, self.otherwise = condition, then, otherwise


class _Assignment(_Node):
    __slots__ = ("op", "lhs", "rhs")

    def __init__(self, op, lhs, rhs):
        self.op, self.lhs, self.rhs = op, lhs, rhs


# -- parser: lexy's expression_production, by hand --------------------------------------------
#
# BehaviorTree.CPP parses with lexy's Pratt parser.  Operators have binding powers (lhs, rhs);
# the operator groups (math, bitwise, string) come from dsl::groups, and one expression
# production keeps a single group for all its operators.  Errors are reported where lexy
# reports them.

_MATH_GROUP, _BIT_GROUP, _STRING_GROUP = 1, 2, 3


class _Op:
    __slots__ = ("text", "not_followed_by", "kind", "lbp", "rbp", "group")

    def __init__(self, text, not_followed_by, kind, lbp, rbp, group=0):
        self.text, self.not_followed_by, self.kind = text, not_followed_by, kind
        self.lbp, self.rbp, self.group = lbp, rbp, group


_ASSIGNMENTS = [_Op(text, "=" if text == "=" else "", "assign", 2, 3) for text in (":=", "=", "+=", "-=", "*=", "/=")]
_CONDITIONAL = [_Op("?", "", "if", 4, 5)]
_LOGICAL = [_Op("||", "", "binary", 6, 7), _Op("&&", "", "binary", 6, 7)]
_COMPARISONS = [_Op(t, "", "compare", 8, 9) for t in ("==", "!=", "<", ">", "<=", ">=")]
_INFIX = _ASSIGNMENTS + _CONDITIONAL + _LOGICAL + _COMPARISONS + [
    _Op("+", "=", "binary", 10, 11, _MATH_GROUP),
    _Op("-", "=", "binary", 10, 11, _MATH_GROUP),
    _Op("*", "=", "binary", 12, 13, _MATH_GROUP),
    _Op("/", "=", "binary", 12, 13, _MATH_GROUP),
    _Op("|", "|", "binary", 10, 11, _BIT_GROUP),
    _Op("^", "", "binary", 10, 11, _BIT_GROUP),
    _Op("&", "&", "binary", 12, 13, _BIT_GROUP),
    _Op("..", "", "binary", 10, 11, _STRING_GROUP),
]
_PREFIX = [
    _Op("-", "", "prefix", 0, 15, _MATH_GROUP),
    _Op("~", "", "prefix", 0, 15, _BIT_GROUP),
    _Op("!", "=", "prefix", 0, 15, _BIT_GROUP),
]


def _by_length(ops):
    return tuple(sorted(ops, key=lambda op: -len(op.text)))


# The infix operators allowed after an operand parsed for a minimum binding power.  Deliberate:
# lexy 4.8.2's tables also list + - at 12 and * / at 14 (the math chain is reached a second time
# through '..'), which makes those right-associative; upstream fixed it (BehaviorTree.CPP #1029).
_INFIX_FROM = {bp: _by_length(op for op in _INFIX if op.lbp >= bp) for bp in (2, 3, 5, 7, 9, 11, 13, 15)}
_PREFIX_OPS = _by_length(_PREFIX)
_COMPARISON_OPS = _by_length(_COMPARISONS)
_ASSIGNMENT_OPS = _by_length(_ASSIGNMENTS)
_CONDITIONAL_OPS = _by_length(_CONDITIONAL)

_MAX_OPERATORS = 256  # lexy's max_operator_nesting, which counts every operator of an expression
_MAX_DEPTH = 200  # nested parentheses and ?: (ours: keeps Python's stack safe)


class _ExpressionState:
    """lexy's per-production state: the operator group in use and the operator count."""

    __slots__ = ("nested", "group", "operators")

    def __init__(self, nested: bool):
        self.nested, self.group, self.operators = nested, 0, 0


class _Parser:
    def __init__(self, source: str):
        self.src = source
        self.n = len(source)
        self.pos = 0
        self.depth = 0

    def fail(self, message: str, offset: int):
        raise ScriptSyntaxError(self.src, message, offset)

    def skip_whitespace(self, nested: bool) -> None:
        # Top level: blanks, newlines and backslash-newline.  Inside () and between ? and :
        # also \r, \f, \v (lexy's ascii::space).
        src, n, pos = self.src, self.n, self.pos
        while pos < n:
            c = src[pos]
            if c == " " or c == "\t" or c == "\n":
                pos += 1
            elif c == "\r":
                if src.startswith("\n", pos + 1):
                    pos += 2
                elif nested:
                    pos += 1
                else:
                    break
            elif c == "\\":
                if src.startswith("\n", pos + 1):
                    pos += 2
                elif src.startswith("\r\n", pos + 1):
                    pos += 3
                else:
                    self.fail("expected a newline after '\\'", pos + 1)
            elif nested and (c == "\f" or c == "\v"):
                pos += 1
            else:
                break
        self.pos = pos

    def match(self, ops) -> _Op | None:
        """The longest operator at the cursor (lexy's literal trie), not consumed."""
        src, pos = self.src, self.pos
        for op in ops:
            if src.startswith(op.text, pos):
                nf = op.not_followed_by
                if nf and src.startswith(nf, pos + len(op.text)):
                    continue
                return op
        return None

    # -- statements

    def script(self) -> list[_Node]:
        self.skip_whitespace(False)
        if self.pos == self.n:
            self.fail("empty script", self.pos)
        statements = []
        while True:
            statements.append(self.expression(False))
            if self.pos == self.n:
                return statements
            if self.src[self.pos] != ";":
                self.fail("expected ';'", self.pos)
            separator = self.pos
            self.pos += 1
            self.skip_whitespace(False)
            if self.pos == self.n:
                self.fail("unexpected trailing ';'", separator)

    # -- expressions

    def expression(self, nested: bool) -> _Node:
        if nested:
            self.depth += 1
            if self.depth > _MAX_DEPTH:
                self.fail("expression nested too deeply", self.pos)
            self.skip_whitespace(True)
        node = self.parse(2, _ExpressionState(nested))
        if nested:
            self.depth -= 1
        return node

    def parse(self, min_bp: int, state: _ExpressionState) -> _Node:
        lhs = self.operand(state)
        ops = _INFIX_FROM[min_bp]
        if not ops:
            return lhs
        while True:
            op = self.match(ops)
            if op is None:
                return lhs
            lhs = self.infix(op, lhs, state)

    def take(self, op: _Op, state: _ExpressionState) -> None:
        """Consume an operator the way lexy's continuation does: count it, check its group."""
        start = self.pos
        if state.operators >= _MAX_OPERATORS:
            self.fail(f"more than {_MAX_OPERATORS} operators in one expression: add parentheses", start)
        state.operators += 1
        if op.group:
            if not state.group:
                state.group = op.group
            elif state.group != op.group:
                self.fail(f"operator '{op.text}' cannot be mixed with the previous operators: add parentheses", start)
        self.pos += len(op.text)
        self.skip_whitespace(state.nested)

    def not_chained(self, ops) -> None:
        op = self.match(ops)
        if op is not None:
            self.fail(f"operator '{op.text}' cannot be chained: add parentheses", self.pos)

    def infix(self, op: _Op, lhs: _Node, state: _ExpressionState) -> _Node:
        self.take(op, state)
        kind = op.kind
        if kind == "binary":
            return _Binary(op.text, lhs, self.parse(op.rbp, state))
        if kind == "compare":
            ops, operands = [op.text], [lhs]
            while True:
                operands.append(self.parse(op.rbp, state))
                nxt = self.match(_COMPARISON_OPS)
                if nxt is None:
                    return _Comparison(ops, operands)
                ops.append(nxt.text)
                self.pos += len(nxt.text)
                self.skip_whitespace(state.nested)
        if kind == "if":
            then = self.expression(True)
            if not self.src.startswith(":", self.pos):
                self.fail("expected ':'", self.pos)
            self.pos += 1
            self.skip_whitespace(state.nested)
            node = _If(lhs, then, self.parse(op.rbp, state))
            self.not_chained(_CONDITIONAL_OPS)
            return node
        node = _Assignment(op.text, lhs, self.parse(op.rbp, state))
        self.not_chained(_ASSIGNMENT_OPS)
        return node

    def operand(self, state: _ExpressionState) -> _Node:
        op = self.match(_PREFIX_OPS)
        if op is not None:
            self.take(op, state)
            return _Unary(op.text, self.parse(op.rbp, state))
        return self.atom(state)

    def atom(self, state: _ExpressionState) -> _Node:
        src, pos = self.src, self.pos
        c = src[pos] if pos < self.n else ""
        if c == "(":
            self.pos += 1
            self.skip_whitespace(state.nested)
            node = self.expression(True)
            if not src.startswith(")", self.pos):
                self.fail("expected ')'", self.pos)
            self.pos += 1
            self.skip_whitespace(state.nested)
            return node
        # No word boundary, as in the grammar: 'trueish' is 'true' then 'ish', an error.
        if src.startswith("true", pos):
            self.pos += 4
            node = _Literal(1)
        elif src.startswith("false", pos):
            self.pos += 5
            node = _Literal(0)
        elif c and ((c.isalpha() or c == "_" or c == "@") if c.isascii() else c.isidentifier()):
            end = pos + 1
            while end < self.n and _continues_name(src[end]):
                end += 1
            self.pos = end
            node = _Name(src[pos:end])
        elif c == "'" or c == '"':
            node = _Literal(self.string(c))
        else:
            end = _scan_real(src, pos)
            if end is not None:
                node = _Literal(self.real(pos, end))
            elif c == "+" or c == "-" or "0" <= c <= "9":
                node = _Literal(self.integer())
            else:
                self.fail("expected an operand", pos)
        self.skip_whitespace(state.nested)
        return node

    def string(self, quote: str) -> str:
        src, start = self.src, self.pos + 1
        end = start
        while end < self.n:
            ch = src[end]
            if ch == quote:
                self.pos = end + 1
                return src[start:end]
            if ch > "\x7f":
                self.fail("strings can hold ASCII characters only", end)
            end += 1
        self.fail(f"missing closing {quote}", start)

    def real(self, start: int, end: int) -> float:
        text = self.src[start:end]
        value = float(text)
        nonzero = text.lstrip("+-").lower().split("e")[0].strip("0.") != ""
        if math.isinf(value) or (nonzero and abs(value) < _DBL_MIN):  # std::stod's ERANGE
            self.fail("number out of the range of a double", start)
        self.pos = end
        return value

    def integer(self) -> int:
        src, pos = self.src, self.pos
        if src.startswith(("0x", "0X"), pos):
            begin = end = pos + 2
            while end < self.n and src[end] in "0123456789abcdefABCDEF":
                end += 1
            if end == begin:
                self.fail("expected a hexadecimal digit", begin)
            value = int(src[begin:end], 16)
        else:
            begin = pos + 1 if src[pos] in "+-" else pos
            end = begin
            while end < self.n and "0" <= src[end] <= "9":
                end += 1
            if end == begin:
                self.fail("expected a digit", begin)
            value = int(src[pos:end])
        if not -(2**63) <= value < 2**63:
            self.fail("integer overflow", begin)
        if end < self.n and (src[end] == "." or src[end] == "_" or (src[end].isascii() and src[end].isalpha())):
            self.fail("invalid suffix on integer literal", end)
        self.pos = end
        return value


def _continues_name(c: str) -> bool:
    if c.isascii():
        return c.isalnum() or c == "_"
    return ("a" + c).isidentifier()


def _digits(src: str, pos: int) -> int:
    n = len(src)
    while pos < n and "0" <= src[pos] <= "9":
        pos += 1
    return pos


def _scan_real(src: str, pos: int) -> int | None:
    """The end of a double literal at ``pos`` (``[+-]digits(.digits[exp] | exp)`` and no '.', letter
    or '_' after it), or None: lexy's Real token, which matches all of it or nothing."""
    n = len(src)
    if pos < n and src[pos] in "+-":
        pos += 1
    end = _digits(src, pos)
    if end == pos:
        return None
    pos = end

    def exponent(p):
        if p < n and src[p] in "eE":
            p += 1
            if p < n and src[p] in "+-":
                p += 1
            e = _digits(src, p)
            return e if e > p else -1
        return None

    if pos < n and src[pos] == ".":
        end = _digits(src, pos + 1)
        if end == pos + 1:
            return None
        pos = end
        e = exponent(pos)
        if e == -1:
            return None
        if e is not None:
            pos = e
    else:
        e = exponent(pos)
        if e is None or e == -1:
            return None
        pos = e
    if pos < n and (src[pos] == "." or src[pos] == "_" or (src[pos].isascii() and src[pos].isalpha())):
        return None
    return pos


# -- compiled form: closures over (env, enums) ---------------------------------------------

_Code = Callable[[Any, Any], Any]


def _compile(node: _Node) -> _Code:
    if isinstance(node, _Literal):
        value = node.value
        return lambda env, enums: value
    if isinstance(node, _Name):
        return _compile_name(node.name)
    if isinstance(node, _Unary):
        return _compile_unary(node.op, _compile(node.operand))
    if isinstance(node, _Binary):
        return _compile_binary(node.op, _compile(node.lhs), _compile(node.rhs))
    if isinstance(node, _Comparison):
        return _compile_comparison(node.ops, [_compile(o) for o in node.operands])
    if isinstance(node, _If):
        return _compile_if(_compile(node.condition), _compile(node.then), _compile(node.otherwise))
    if isinstance(node, _Assignment):
        return _compile_assignment(node.op, node.lhs, _compile(node.rhs))
    raise AssertionError(node)


def _compile_name(name: str) -> _Code:
    def read(env, enums):
        if enums and name in enums:  # enums shadow entries, as in ExprName
            return float(enums[name])
        try:
            return env.get(name)
        except KeyError:
            if env.contains(name):
                return None
            raise ScriptRuntimeError(f"variable '{name}' not found") from None

    return read


def _compile_unary(op: str, operand: _Code) -> _Code:
    if op == "-":

        def negate(env, enums):
            v = operand(env, enums)
            return -v if type(v) is float else _unary("-", v)

        return negate
    return lambda env, enums: _unary(op, operand(env, enums))


def _compile_binary(op: str, lhs: _Code, rhs: _Code) -> _Code:
    fast = {"+": operator.add, "-": operator.sub, "*": operator.mul}.get(op)
    if fast is not None:

        def arithmetic(env, enums):
            a = lhs(env, enums)
            b = rhs(env, enums)
            if type(a) is float and type(b) is float:
                return fast(a, b)
            return _binary(op, a, b)

        return arithmetic
    return lambda env, enums: _binary(op, lhs(env, enums), rhs(env, enums))


def _compile_comparison(ops: list[str], operands: list[_Code]) -> _Code:
    if len(ops) == 1:
        op, lhs, rhs = ops[0], operands[0], operands[1]
        return lambda env, enums: 1.0 if _compare(op, lhs(env, enums), rhs(env, enums), enums) else 0.0
    links = list(zip(ops, operands[1:]))
    first = operands[0]

    def chain(env, enums):
        a = first(env, enums)
        for op, code in links:  # later operands are evaluated only while the chain holds
            b = code(env, enums)
            if not _compare(op, a, b, enums):
                return 0.0
            a = b
        return 1.0

    return chain


def _compile_if(condition: _Code, then: _Code, otherwise: _Code) -> _Code:
    def choose(env, enums):
        v = condition(env, enums)
        if v is None:
            raise ScriptRuntimeError("the condition of [?:] is not initialized")
        return then(env, enums) if _condition(v) else otherwise(env, enums)

    return choose


def _compile_assignment(op: str, target: _Node, rhs: _Code) -> _Code:
    if not isinstance(target, _Name):
        # BehaviorTree.CPP accepts `1 := 2` at parse time and fails when it runs.
        def not_an_entry(env, enums):
            raise ScriptRuntimeError(f"the left operand of [{op}] is not a blackboard entry")

        return not_an_entry
    name = target.name

    def assign(env, enums):
        if op != ":=" and not env.contains(name):
            raise ScriptRuntimeError(
                f"the blackboard entry [{name}] doesn't exist yet: use [:=] instead of [{op}] to create it"
            )
        # BehaviorTree.CPP creates the entry before evaluating the right side, so a failing
        # `x := nope` leaves an empty x; we create nothing until there is a value (deliberate).
        value = rhs(env, enums)
        if value is None:
            raise _not_initialized("right", op)
        try:
            dst = env.get(name)
        except KeyError:
            dst = None
        if op == ":=" or op == "=":
            new = _assigned(name, dst, value, enums)
        else:
            new = _compound(op, name, dst, value)
        env.set(name, new)
        return new

    return assign


def _names(node: _Node, reads: set, writes: set) -> None:
    if isinstance(node, _Name):
        reads.add(node.name)
    elif isinstance(node, _Unary):
        _names(node.operand, reads, writes)
    elif isinstance(node, _Binary):
        _names(node.lhs, reads, writes)
        _names(node.rhs, reads, writes)
    elif isinstance(node, _Comparison):
        for o in node.operands:
            _names(o, reads, writes)
    elif isinstance(node, _If):
        for o in (node.condition, node.then, node.otherwise):
            _names(o, reads, writes)
    elif isinstance(node, _Assignment):
        if isinstance(node.lhs, _Name):
            writes.add(node.lhs.name)
            if node.op not in (":=", "="):
                reads.add(node.lhs.name)
        _names(node.rhs, reads, writes)


# -- the API -------------------------------------------------------------------------------


class Script:
    """A parsed script: evaluate it as often as needed.

    ``reads`` are the entry names it reads (operands, and the targets of ``+=`` and the like),
    ``writes`` the names it assigns; both as written, ``@`` included, enum names included (which
    names are enums is known only when it runs).
    """

    __slots__ = ("source", "reads", "writes", "_code")

    def __init__(self, source: str, statements: list[_Node]):
        self.source = source
        reads: set[str] = set()
        writes: set[str] = set()
        for statement in statements:
            _names(statement, reads, writes)
        self.reads = frozenset(reads)
        self.writes = frozenset(writes)
        self._code = [_compile(s) for s in statements]

    def evaluate(self, env: Environment) -> Any:
        """Run every statement; the last one's value (None when it is empty, as ``1 .. 2`` is).

        Raises ScriptRuntimeError; statements before the failing one keep their effects.
        """
        enums = getattr(env, "enums", None) or None
        try:
            for code in self._code:
                value = code(env, enums)
        except ScriptRuntimeError as exc:
            if exc.source is None:
                exc.source = self.source
            raise
        except RecursionError:
            raise ScriptRuntimeError("the script is nested too deeply", self.source) from None
        return value

    def __repr__(self) -> str:
        return f"Script({self.source!r})"


def parse_script(source: str) -> Script:
    """Parse ``source`` as BehaviorTree.CPP would when it creates the tree; raises ScriptSyntaxError."""
    parser = _Parser(source)
    try:
        statements = parser.script()
    except RecursionError:
        raise ScriptSyntaxError(source, "expression nested too deeply", parser.pos) from None
    return Script(source, statements)
