"""The scripting language (dora_bt.bt.scripting) against BehaviorTree.CPP itself.

The oracle is BehaviorTree.CPP 4.8.2 through its Python bindings (``behaviortreepy``): each script
runs in a ``<Script>`` (or ``<ScriptCondition>``) tree, and its blackboard, status, syntax error
(with the caret position lexy prints) or runtime error is compared with ours.  Without the
bindings those tests skip; the pure-Python tests below them run regardless.
"""

from __future__ import annotations

import html
import math
import re

import numpy as np
import pytest

from dora_bt.bt.scripting import (
    DictEnvironment,
    ScriptError,
    ScriptRuntimeError,
    ScriptSyntaxError,
    parse_script,
    truthy,
)

# -- the oracle ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bt():
    return pytest.importorskip(
        "behaviortreepy", reason="BehaviorTree.CPP's Python bindings (behaviortreepy) are not installed"
    )


def _xml(tag: str, code: str) -> str:
    # Character references keep \n, \t, \r as they are: XML would normalise them in attributes.
    code = html.escape(code, quote=True).replace("\n", "&#10;").replace("\t", "&#9;").replace("\r", "&#13;")
    return f'<root BTCPP_format="4"><BehaviorTree ID="T"><{tag} code="{code}"/></BehaviorTree></root>'


def _blackboard(bt, seed: dict | None):
    bb = bt.Blackboard.create()
    for key, value in (seed or {}).items():
        if isinstance(value, bool):
            bb.set_bool(key, value)
        elif isinstance(value, int):
            bb.set_int(key, value)
        elif isinstance(value, float):
            bb.set_double(key, value)
        else:
            bb.set_string(key, value)
    return bb


class OracleSyntaxError(Exception):
    pass


class OracleRuntimeError(Exception):
    pass


def run_oracle(bt, code: str, seed: dict | None = None, condition: bool = False):
    """BehaviorTree.CPP's (status, blackboard root); raises OracleSyntaxError / OracleRuntimeError."""
    factory = bt.BehaviorTreeFactory()
    try:
        tree = factory.create_tree_from_text(_xml("ScriptCondition" if condition else "Script", code), _blackboard(bt, seed))
    except Exception as exc:  # RuntimeError, or std::out_of_range from stod as another type
        raise OracleSyntaxError(str(exc)) from None
    try:
        status = tree.tick_once()
    except RuntimeError as exc:
        raise OracleRuntimeError(str(exc)) from None
    return status, tree.root_blackboard()


def lexy_caret(message: str) -> tuple[int, int] | None:
    """(line, column) of the first error lexy reports, from its caret drawing."""
    line = None
    for text in message.split("\n"):
        if m := re.match(r"^\s*(\d+) \| ", text):
            line = int(m.group(1))
        elif m := re.match(r"^\s*\| (\s*)\^", text):
            return line, len(m.group(1)) + 1
    return None


_DOUBLE = re.compile(r"^-?(\d+\.\d{6}|inf|nan)$")  # std::to_string(double)


def assert_same_entry(key: str, ours, bb) -> None:
    """Our value against BehaviorTree.CPP's entry: kind (int/double/string) and value."""
    text = bb.get_string(key)
    if isinstance(ours, bool):
        assert text == str(int(ours)), key
    elif isinstance(ours, int):
        assert text == str(ours), f"{key}: BehaviorTree.CPP holds {text!r}, we hold the int {ours!r}"
    elif isinstance(ours, float):
        assert _DOUBLE.match(text), f"{key}: BehaviorTree.CPP holds {text!r}, we hold the double {ours!r}"
        theirs = bb.get_double(key)
        assert (math.isnan(ours) and math.isnan(theirs)) or math.isclose(theirs, ours, rel_tol=1e-12, abs_tol=1e-12), key
    else:
        assert isinstance(ours, str), key
        assert text == ours, key


def run_ours(code: str, seed: dict | None = None):
    env = DictEnvironment(dict(seed or {}))
    return parse_script(code).evaluate(env), env


# -- scripts both engines run: the final blackboards must agree --------------------------------

SEED = {"n": 3, "f": 1.25, "s": "ab", "b": True}

SCRIPTS = [
    # literals
    "x := 3", "x := +3", "x := 007", "x := 0x1F", "x := 0XfF", "x := 9223372036854775807", "x := 0x7FFFFFFFFFFFFFFF",
    "x := 3.5", "x := 1e3", "x := 2.5E-3", "x := +1.5", "x := 0.0e-999", "x := 'single'", 'x := "double"', "x := ''",
    "x := 'say \"hi\"'", "x := \"it's\"", "x := 'a\nb'", "x := true", "x := false", "x := -3", "x := --3", "x := - -3",
    # assignment
    "x := 3; x = 2.0", "x := 3.5; x = 2", "x := 3; x := 4", "x := 'a'; x = 'b'", "x := 3; x += 1", "x := 3; x -= 1; x *= 3",
    "x := 4; x /= 2", "x := 3.0; x /= 2", "x := 'a'; x += 'b'", "x := 1; y := x; y += 1", "(x) := 5",
    "x := (y := 5) + 1", "x := 1 ? y := 2 : 3", "x := 1 + (y := 2)", "x := 2.5; x = '5'", "x := 2.5; x = 'true'",
    "x := 2.5; x = 'false'", "x := 2.5; x = '0x10'", "x := 2.5; x = ' 7.5abc'",
    ("n = 2.0", SEED), ("f = 2", SEED), ("b = 0", SEED), ("b = 1.0", SEED), ("b = 2", SEED), ("b += 1", SEED),
    ("s := s .. 'x'", SEED), ("s = 'x'", SEED), ("x := b + 1", SEED), ("x := b .. ''", SEED), ("x := f * 2", SEED),
    ("n += 2", SEED), ("n *= 2.0", SEED), ("y := n", SEED), ("y := s", SEED), ("f -= n", SEED),
    # arithmetic
    "x := 1 + 2", "x := 2 - 5", "x := 2 * 3", "x := 7 / 2", "x := -7 / 2", "x := 1 / 0", "x := -1 / 0", "x := 0 / 0",
    "x := 2 * -3", "x := 1 + 2 * 3", "x := (1 + 2) * 3", "x := 1 * 2 + 3 * 4", "x := 2 * 3 - 4", "x := 0.1 + 0.2",
    "x := 1e300 * 1e300", "x := 'a' + 'b'", "x := 1 +2", "x := 1 -2", "x := 1-2", "x := 1 + +2.5", "x := 9007199254740991 + 1",
    # unary
    "x := -(2)", "x := !0", "x := !3", "x := !!3", "x := !(0/0)", "x := ~5", "x := ~2.5", "x := ~~3", ("x := -f", SEED),
    # bitwise
    "x := 5 & 3", "x := 5 | 3", "x := 5 ^ 3", "x := 5.0 & 3", "x := 6 & 3 | 8", "x := 8 | 6 & 3", "x := 5 ^ 1 | 2",
    "x := 5 | 1 ^ 2", "x := 0xFF & 0x0F", ("x := n & 1", SEED), ("x := b | 2", SEED),
    # logic: one level, left to right, no short-circuit
    "x := 1 && 0", "x := 1 || 0", "x := 2.0 && 1", "x := 0.5 || 0", "x := true && false", "x := 1 || 0 && 0",
    "x := 1 && 0 || 1", "x := 1 && 0 == 0", "x := (0/0) && 1", ("x := b && n > 2", SEED),
    # comparison
    "x := 1 == 1.0", "x := 1 == 1.00000001", "x := 1 == 1.0000002", "x := 100000000 == 100000001", "x := 1 != 2",
    "x := 1 != 1.00000001", "x := 1 < 2", "x := 2 <= 2", "x := 3 > 2", "x := 2 >= 3", "x := 'abc' == 'abc'",
    "x := 'abc' < 'abd'", "x := 'b' > 'abc'", "x := 'a' <= 'a'", "x := 'a' == \"a\"", "x := 'A' < 'a'", "x := '3' == 3",
    "x := 3 == '3.0'", "x := ' 3' == 3", "x := '3abc' == 3", "x := '+3' == 3", "x := 'true' == 1", "x := 'false' == 0",
    "x := '1e2' == 100", "x := '0x10' == 16", "x := '0x1p4' == 16", "x := '0x' == 0", "x := '1.' == 1", "x := 'inf' > 5",
    "x := 'INFINITY' > 5", "x := 'nan' < 1", "x := 'nan(1)' == 0", "x := (0/0) < 1", "x := (0/0) == (0/0)",
    "x := 1/0 == 1/0", "x := 1 < 2 < 3", "x := 3 > 2 > 1", "x := 1 < 3 < 2", "x := 1 == 1 == 1", "x := 2 == 2 == 1",
    "x := 1 < 2 == 1", "x := (1 < 2) == 1", "x := 5 > 3 == 1", "x := 1 + 1 > 1 && 2 > 1", "x := 'a' < 'b' < 'c'",
    ("x := s == 'ab'", SEED), ("x := n > 2", SEED), ("x := b == true", SEED), ("x := f == 1.25", SEED), ("x := s < 'b'", SEED),
    # ternary
    "x := 1 ? 2 : 3", "x := 0 ? 2 : 3", "x := 2 ? 'y' : 3", "x := '1' ? 2 : 3", "x := '0' ? 2 : 3", "x := ' 2x' ? 2 : 3",
    "x := 1 == 1 ? 'y' : 'n'", "x := 0 ? 1 : 2 == 2", "x := 1 ? 1 : 0 || 1", "x := 0.5 ? 'half' : 'none'",
    "x := (1 ? 2 : 3)", "x := 1 + 1 ? 2 & 1 : 0", "x := (0/0) ? 1 : 2", "x := 1 ? (0 ? 1 : 2) : 3", ("x := n ? s : f", SEED),
    # string concatenation
    "x := 'a' .. 'b'", "x := 'a' .. 1", "x := 1 .. 'a'", "x := 2.5 .. 'a'", "x := 'a' .. 'b' .. 'c'",
    "x := 'n=' .. (1 + 2)", "x := 'a' .. (-1)", "x := 1e20 .. ''", "x := 0.1234567 .. ''", "x := 1e-7 .. ''",
    "x := (0/0) .. ''", "x := (-(0/0)) .. ''", "x := (1/0) .. ''", "x := (-0.0) .. ''", "x := 12345678901234567890.0 .. ''",
    "x := 'a' ..\n 'b'", ("x := s .. n", SEED), ("x := s .. f", SEED), "x := true .. ''",
    # statements, whitespace, names
    "x := 1; y := 2", "x:=1;y:=2;z:=x+y", "x := 1 ; y := 2", "x := 1;\ny := 2", "x := 1\n;\ny := 2\n", "\nx := 1",
    "x := (1 +\n 2)", "x := 1 +\n 2", "x := 1\t+\t2", "x := 1 \\\n+ 2", "x := 1\r\n+ 2", "x := (1\r+ 2)", "x := (\r1 + 2)",
    "x := (\x0c1)", "x := 1 ?\n 2 : 3", "x := 1 ?\r 2 : 3", "a := 1; b := a + 1; c := b * 2; a := c", "1 .. 2", "1; 2; 3",
    "é := 1; xé := é + 1", "_a := 1; a1 := _a", "@y := 3", "@y := 3; z := @y", "Ω := 'omega'",
    "x := " + "+".join(["1"] * 256),  # 256 operators, := included: lexy's limit
    "x := (" + "+".join(["1"] * 200) + ") + (" + "+".join(["1"] * 200) + ")",  # the limit is per parenthesis
    "x := " + "(" * 60 + "1" + ")" * 60,
]


def _case_id(case) -> str:
    code, seed = case if isinstance(case, tuple) else (case, None)
    text = code if len(code) < 48 else code[:45] + "..."
    return ("seeded:" if seed else "") + text


def _cases(table):
    return [c if isinstance(c, tuple) else (c, None) for c in table]


@pytest.mark.parametrize(("code", "seed"), _cases(SCRIPTS), ids=[_case_id(c) for c in SCRIPTS])
def test_script_matches_btcpp(bt, code, seed):
    status, bb = run_oracle(bt, code, seed)
    assert status == bt.NodeStatus.SUCCESS
    _, env = run_ours(code, seed)
    assert sorted(env.values) == sorted(bb.get_keys())
    for key, value in env.values.items():
        assert_same_entry(key, value, bb)


CONDITIONS = [
    "1", "0", "true", "false", "2.0", "0.5", "1 + 1", "1 - 1", "!0", "!1", "1 == 1", "1 == 2", "'a' == 'a'", "'a' != 'a'",
    "0/0", "-0.0", "1/0", "1 < 2 < 3", "1 > 2 || 1", "1 ? 1 : 0", "0 ? 1 : 0", "x := 5; x > 4", "x := 5; x < 4",
    ("n > 1", SEED), ("b", SEED), ("s == 'ab'", SEED), ("f", SEED), ("n == 3 && b", SEED), ("b = 0", SEED),
]


@pytest.mark.parametrize(("code", "seed"), _cases(CONDITIONS), ids=[_case_id(c) for c in CONDITIONS])
def test_condition_matches_btcpp(bt, code, seed):
    status, _ = run_oracle(bt, code, seed, condition=True)
    value, _ = run_ours(code, seed)
    assert truthy(value) == (status == bt.NodeStatus.SUCCESS)


CONDITION_ERRORS = ["2", "-1", "-0.5", "0 - 0.5", "'true'", "'1'", "''", "1 .. 2", ("s", SEED), ("n", SEED)]


@pytest.mark.parametrize(("code", "seed"), _cases(CONDITION_ERRORS), ids=[_case_id(c) for c in CONDITION_ERRORS])
def test_condition_errors_match_btcpp(bt, code, seed):
    with pytest.raises(OracleRuntimeError):
        run_oracle(bt, code, seed, condition=True)
    value, _ = run_ours(code, seed)
    with pytest.raises(ScriptRuntimeError):
        truthy(value)


# -- scripts that parse but fail when they run, in both ------------------------------------

RUNTIME_ERRORS = [
    "x = 3", "x += 1", "x -= 1", "y := nope", "y := nope + 1", "x := 'a' + 1", "x := 1 + 'a'", "x := 'a' - 'b'",
    "x := 'a' * 2", "x := 5.5 & 3", "x := 1 | 0.5", "x := !'a'", "x := -'a'", "x := ~'a'", "x := 2 && 1", "x := 1 || 3",
    "x := -1 && 1", "x := 'a' && 1", "x := 1 && 'a'", "x := 'abc' == 3", "x := 1 == 'a'", "x := 1 < 'b'",
    "x := 'true ' == 1", "x := '' == 0", "x := '-' == 0", "x := '.' == 0", "x := 'True' == 1", "x := 1 .. 2",
    "x := 3; x = 2.5", "x := 'a'; x = 3", "x := 3; x := 'a'", "x := 3; x = 'abc'", "x := 3; x += 0.5", "x := 3; x /= 2",
    "x := 'a'; x += 1", "x := 3; x += 'a'", "x := 'a'; x -= 'b'", "x := 'a'; x *= 'b'", "1 := 5", "(1 + 2) := 5",
    "x := 1; x := x < 2 ? 'lt' : 'ge'", "x := 'a' ? 2 : 3", "x := '' ? 2 : 3", "x := 'true' ? 2 : 3", "x := 9007199254740993; y := x + 1",
    "x := 9007199254740993 == 1", "x := 9007199254740993; y := x & 1", "x := ~9.3e18", "x := ~(-9.3e18)",
    "x := '1e400' == 1", "x := '1e-400' == 0", "x := '1e-310' == 0", ("s = 1", SEED), ("s += 1", SEED),
    ("s -= 'a'", SEED), ("n = 'abc'", SEED), ("x := s == 1", SEED), ("x := s + n", SEED), ("x := s && 1", SEED),
]


@pytest.mark.parametrize(("code", "seed"), _cases(RUNTIME_ERRORS), ids=[_case_id(c) for c in RUNTIME_ERRORS])
def test_runtime_error_matches_btcpp(bt, code, seed):
    with pytest.raises(OracleRuntimeError):
        run_oracle(bt, code, seed)
    script = parse_script(code)  # both parse it
    with pytest.raises(ScriptRuntimeError):
        script.evaluate(DictEnvironment(dict(seed or {})))


# -- scripts BehaviorTree.CPP refuses when it creates the tree -----------------------------------

SYNTAX_ERRORS = [
    "x :=", ":= 3", "x := 1;", "x := 1;;", ";", " ", "\n", "x := 1 +", "x := (1 + 2", "x := (1 + )", "x := ()", "x := 3 x",
    "x 3", "x := 3 )", "x := 1\ny := 2", "x := 1\n\ny := 2 +\n\n", "x := 1 + 2 .. 'a'", "x := 'a' .. 1 + 2",
    "x := 1 * 2 .. 'a'", "x := 1 & 2 .. 'a'", "x := !-3", "x := -!3", "x := 1 + 2 == 3 & 3", "x := -1 == !0",
    "x := ~0 == -1", "x := 'a' .. -1", "x := -1 & 3", "x := 1 & 1 > 0 && 1 + 1", "x := 1 + 1 ? 2 : 1 & 0",
    "x := a := 3", "x := y = 3", "x := y += 3", "x := 1 ? 2 : 3 ? 4 : 5", "x := 1 ? 2", "x := 1 ? 2 :", "x := 1 ? 2 ; 3",
    "x := !=3", "x := -=3", "x := 5 -= 3", "trueval := 1", "x := truex", "false_flag := 0", "x := 'é'", "x := 'abc",
    'x := "abc', "x := 'it''s'", "x := 1..2", "x := 1.", "x := 1.5.3", "x := 1.5x", "x := 1e", "x := 1.5e", "x := .5",
    "x := 0x", "x := 0x1G", "x := 0x1.5", "x := 0xFFFFFFFFFFFFFFFF", "x := 9223372036854775808",
    "x := +9223372036854775808", "x := -9223372036854775808", "x := +", "x := + 3", "x := 123abc", "x := 1_0",
    "x := y@", "x := a.b", "x := a..", "x := 1e400", "x := 1e-400", "x := 4e-320", "x := 1 \\ + 2", "x := 1 \\",
    "x := 1\r+ 2", "x := \r1", "x := 1\r", "x := \x0c1", "x := 1 ?\n 2 :\r 3", "x := 1 === 1", "x := 1 <> 2",
    "x := 1 ! 2", "x := a ~ b", "x := (a) (b)", "x := #", "x := 1 ** 2", "x := 1 // 2", "x := 1 & & 2",
    "x := " + "+".join(["1"] * 257),
]


@pytest.mark.parametrize("code", SYNTAX_ERRORS, ids=[_case_id(c) for c in SYNTAX_ERRORS])
def test_syntax_error_matches_btcpp(bt, code):
    with pytest.raises(OracleSyntaxError) as theirs:
        run_oracle(bt, code)
    with pytest.raises(ScriptSyntaxError) as ours:
        parse_script(code)
    assert "\n" not in ours.value.message
    # lexy escapes what it cannot print, which shifts its caret: compare plain ASCII lines only
    line = code.split("\n")[ours.value.line - 1]
    caret = lexy_caret(str(theirs.value))
    if caret is not None and all(" " <= c <= "~" and c != "\\" for c in line):
        assert (ours.value.line, ours.value.column) == caret, str(theirs.value)


# -- where we differ from BehaviorTree.CPP 4.8.2 on purpose ---------------------------------------


@pytest.mark.parametrize(
    ("code", "theirs", "ours"),
    [
        ("x := 10 - 3 - 2", 9.0, 5.0),  # 4.8.2: 10 - (3 - 2); upstream fixed it (#1029)
        ("x := 10 - 3 + 2", 5.0, 9.0),
        ("x := 8 / 4 / 2", 4.0, 1.0),
        ("x := 8 / 4 * 2", 1.0, 4.0),
        ("x := 1 - 2 * 3 - 4", -1.0, -9.0),
    ],
)
def test_deviation_left_associative_arithmetic(bt, code, theirs, ours):
    _, bb = run_oracle(bt, code)
    assert bb.get_double("x") == theirs
    assert run_ours(code)[1].values["x"] == ours


def test_deviation_string_into_numeric_entry_keeps_its_type(bt):
    # 4.8.2 turns the untyped int entry into a double; we convert into the entry's type, as it does
    # for typed entries (seeded through Blackboard.set_int).
    _, bb = run_oracle(bt, "x := 3; x = '5'")
    assert bb.get_string("x") == "5.000000"
    _, bb = run_oracle(bt, "n = '5'", {"n": 3})
    assert bb.get_string("n") == "5"
    value = run_ours("x := 3; x = '5'")[1].values["x"]
    assert value == 5 and type(value) is int
    with pytest.raises(ScriptRuntimeError, match="integer entry"):
        run_ours("x := 3; x = '5.5'")


def test_deviation_complement_of_nan_raises(bt):
    _, bb = run_oracle(bt, "x := ~(0/0)")  # an undefined cast in C++, 2**63 on x86
    assert bb.get_double("x") == 2.0**63
    with pytest.raises(ScriptRuntimeError, match=r"\[~\]"):
        run_ours("x := ~(0/0)")


def test_deviation_empty_script(bt):
    run_oracle(bt, "")  # <Script code=""> is accidentally a no-op in 4.8.2
    with pytest.raises(OracleSyntaxError, match="Empty Script"):
        run_oracle(bt, "  ")
    for code in ("", "  ", "\n"):
        with pytest.raises(ScriptSyntaxError, match="empty script"):
            parse_script(code)


# -- pure Python: no oracle needed -----------------------------------------------------------


@pytest.mark.parametrize(
    ("code", "value"),
    [
        ("3", 3), ("0x10", 16), ("+7", 7), ("3.0", 3.0), ("true", 1), ("false", 0), ("'s'", "s"), ("-3", -3.0),
        ("1 + 2", 3.0), ("1 < 2", 1.0), ("2 < 1", 0.0), ("!0", 1.0), ("5 & 3", 1.0), ("1 ? 2 : 3", 2), ("1 && 1", 1.0),
        ("x := 3", 3), ("x := 3; x = 2.0", 2), ("x := 2.0; x = 3", 3.0), ("1; 'last'", "last"), ("1 .. 2", None),
        ("'a' .. 1.5", "a1.500000"), ("x := 3; x += 1", 4), ("x := 1.0; x += 1", 2.0),
    ],
)
def test_value_and_type(code, value):
    result, _ = run_ours(code)
    assert result == value and type(result) is type(value)


def test_bool_entries_stay_bool():
    env = DictEnvironment({"b": True})
    assert parse_script("b = 0").evaluate(env) is False
    assert parse_script("b = 1.0").evaluate(env) is True
    assert parse_script("b = 'true'").evaluate(env) is True
    assert parse_script("b += 1").evaluate(env) == 2  # BehaviorTree.CPP keeps a 2 in its bool entry too
    assert parse_script("x := b").evaluate(DictEnvironment({"b": False})) is False


def test_syntax_error_positions():
    cases = {
        "x := 1 + 2 .. 'a'": (11, 1, 12),
        "x := 1\ny := 2": (7, 2, 1),
        "x := (1 +\n  2": (13, 2, 4),
        "x := 'abc": (6, 1, 7),
        "x := 123abc": (8, 1, 9),
        "a := 1;\nb := 2 +\n  ;": (19, 3, 3),
        "x := 1;": (6, 1, 7),
        "x := a := 3": (7, 1, 8),
        "x := 0xFFFFFFFFFFFFFFFF": (7, 1, 8),
        "x := 'aé'": (7, 1, 8),
        "é := 'é'": (6, 1, 7),
        "": (0, 1, 1),
    }
    for code, (offset, line, column) in cases.items():
        with pytest.raises(ScriptSyntaxError) as exc:
            parse_script(code)
        e = exc.value
        assert (e.offset, e.line, e.column) == (offset, line, column), code
        assert e.source == code
        assert str(e) == f"{e.message} at line {line}, column {column}"
        assert "\n" not in str(e)
        assert isinstance(e, ScriptError)


def test_deep_nesting_is_a_syntax_error_not_a_crash():
    parse_script("x := " + "(" * 150 + "1" + ")" * 150)
    with pytest.raises(ScriptSyntaxError, match="nested too deeply"):
        parse_script("x := " + "(" * 1000 + "1" + ")" * 1000)


def test_enums():
    env = DictEnvironment({"RED": 5}, enums={"RED": 1, "BLUE": 2})
    assert parse_script("c := BLUE").evaluate(env) == 2.0
    assert parse_script("BLUE == 2 && RED == 1").evaluate(env) == 1.0  # enums shadow entries
    assert parse_script("'BLUE' == 2").evaluate(env) == 1.0  # StringToDouble knows enum names
    assert parse_script("x := 3; x = 'BLUE'").evaluate(env) == 2
    assert parse_script("RED := 7; y := RED").evaluate(env) == 1.0  # the write goes to the entry
    assert env.values["RED"] == 7
    assert parse_script("t := 'RED' .. ''").evaluate(env) == "RED"
    assert parse_script("x = 'RED'").evaluate(env) == 1  # a string into a number: the enum's value
    with pytest.raises(ScriptRuntimeError):
        parse_script("'GREEN' == 2").evaluate(env)


def test_empty_entries():
    env = DictEnvironment({"e": None})
    for code, match in [
        ("x := e", "right operand of the operator \\[:=\\]"),
        ("x := e + 1", "left operand of the operator \\[\\+\\]"),
        ("x := 1 == e", "right operand"),
        ("e += 1", "left operand of the operator \\[\\+=\\]"),
        ("x := e ? 1 : 2", "condition"),
        ("x := -e", "not initialized"),
    ]:
        with pytest.raises(ScriptRuntimeError, match=match):
            parse_script(code).evaluate(env)
    assert parse_script("e = 'now set'").evaluate(env) == "now set"
    assert parse_script("1 .. 2").evaluate(env) is None
    with pytest.raises(ScriptRuntimeError, match="empty"):
        truthy(None)


class Pose:
    def __init__(self, x):
        self.x = x


def test_other_python_objects():
    p, q = Pose(1), Pose(2)
    env = DictEnvironment({"p": p, "q": q, "n": 1})
    assert parse_script("r := p").evaluate(env) is p
    assert parse_script("p = q").evaluate(env) is q
    for code in ["x := p + 1", "x := p == 1", "x := p == q", "x := p .. 'a'", "x := -p", "x := !p", "x := p ? 1 : 2",
                 "x := p && 1", "p = 3", "n = p", "n += p", "p += 1", "x := 'a'; x = p"]:
        with pytest.raises(ScriptRuntimeError, match="Pose") as exc:
            parse_script(code).evaluate(env)
        assert "\n" not in str(exc.value)
    with pytest.raises(ScriptRuntimeError):
        truthy(p)


def test_numpy_scalars_are_numbers():
    env = DictEnvironment({"a": np.int64(3), "f": np.float64(1.5), "g": np.float32(0.5)})
    assert parse_script("a + f + g").evaluate(env) == 5.0
    assert parse_script("a == 3 && f > 1").evaluate(env) == 1.0
    assert parse_script("a += 1").evaluate(env) == 4 and type(env.values["a"]) is int
    assert parse_script("x := 'v' .. f").evaluate(env) == "v1.500000"
    assert truthy(np.float64(1.0)) and not truthy(np.int64(0))


def test_root_names_and_dict_environment():
    env = DictEnvironment()
    assert parse_script("@x := 1; y := x + @x").evaluate(env) == 2.0
    assert env.values == {"x": 1, "y": 2.0}
    assert env.contains("@y") and env.get("@y") == 2.0


def test_runtime_error_messages():
    with pytest.raises(ScriptRuntimeError) as exc:
        parse_script("a := 1;\nb = 2").evaluate(DictEnvironment())
    assert "[b]" in exc.value.message and ":=" in exc.value.message
    assert str(exc.value) == f"{exc.value.message} in script [a := 1; b = 2]"
    with pytest.raises(ScriptRuntimeError, match="variable 'nope' not found"):
        parse_script("x := nope").evaluate(DictEnvironment())
    env = DictEnvironment()
    with pytest.raises(ScriptRuntimeError):
        parse_script("a := 1; b := nope; c := 2").evaluate(env)
    assert env.values == {"a": 1}  # earlier statements keep their effect; the failing one leaves nothing


def test_reads_and_writes():
    s = parse_script("x := a + b; y += 1; z = c ? d : e; (w) := 1; 1 := q; @r := @s; t := !u < v")
    assert s.reads == {"a", "b", "y", "c", "d", "e", "q", "@s", "u", "v"}
    assert s.writes == {"x", "y", "z", "w", "@r", "t"}
    assert parse_script("3").reads == frozenset() and parse_script("3").writes == frozenset()


@pytest.mark.parametrize(
    ("value", "expected"),
    [(True, True), (False, False), (1, True), (0, False), (1.0, True), (0.0, False), (-0.0, False), (0.25, True),
     (math.nan, True), (math.inf, True), (2, None), (-1, None), (-0.5, None), ("true", None), ("", None), (None, None),
     (Pose(0), None)],
)
def test_truthy(value, expected):
    if expected is None:
        with pytest.raises(ScriptRuntimeError):
            truthy(value)
    else:
        assert truthy(value) is expected
