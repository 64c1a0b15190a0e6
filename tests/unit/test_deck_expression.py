"""Expressions: precedence, functions, names, errors."""

import math

import pytest

from deckrun.deck.expression import ExpressionError, compile_expression, format_number


@pytest.mark.parametrize("text, value", [
    ("1+2*3", 7), ("(1+2)*3", 9), ("2^3^2", 512), ("-2^2", -4), ("2^-1", 0.5),
    ("10/4", 2.5), ("1.0e-4*1e6", 100), ("+3", 3), ("--2", 2),
    ("1 < 2", 1), ("2 <= 1", 0), ("3 > 2 && 2 >= 2", 1), ("0 || 0", 0), ("!0", 1), ("!(1 == 1)", 0),
    ("1 != 2", 1), ("1 + 1 == 2", 1),
    ("sqrt(16) + abs(-2)", 6), ("min(3, 1, 2)", 1), ("max(3, 1, 2)", 3), ("exp(0) + log(1)", 1),
    ("sin(0) + cos(0) + tan(0)", 1), ("pi", math.pi),
])
def test_values(text, value):
    assert compile_expression(text).evaluate() == pytest.approx(value)


def test_variables_and_quantities():
    expr = compile_expression("PE >= 0.3 && v_n > 1", ["PE", "phi"])
    assert expr.names == {"PE"} and expr.variables == {"n"}
    assert expr.truth({"PE": 0.31}.__getitem__, {"n": 2.0}.__getitem__)
    assert not expr.truth({"PE": 0.29}.__getitem__, {"n": 2.0}.__getitem__)


def test_logic_short_circuits():
    assert compile_expression("0 && 1/0").evaluate() == 0.0
    assert compile_expression("1 || 1/0").evaluate() == 1.0


@pytest.mark.parametrize("text, fragment, offset", [
    ("1/0", "division by zero", 2),
    ("2*(1/(3-3))", "division by zero", 6),
    ("sqrt(-1)", "domain error: sqrt(-1)", 0),
    ("log(0)", "domain error: log(0)", 0),
    ("(-8)^0.5", "negative base", 5),
    ("0^-1", "division by zero", 2),
    ("exp(1000)", "numerical overflow", 0),
    ("1 +", "incomplete expression", 3),
    ("1 $ 2", "unexpected character '$'", 2),
    ("foo(1)", "unknown function 'foo'", 0),
    ("min(1)", "two or more arguments", 0),
    ("sqrt", "needs parentheses", 0),
    ("", "empty expression", 0),
])
def test_errors(text, fragment, offset):
    with pytest.raises(ExpressionError) as info:
        compile_expression(text).evaluate()
    assert fragment in info.value.message
    assert info.value.offset == offset


def test_unknown_name_suggests():
    with pytest.raises(ExpressionError) as info:
        compile_expression("PEE > 1", ["PE", "phi"])
    assert info.value.hint == "PE"


@pytest.mark.parametrize("value, text", [(500.0, "500"), (100.00000000000001, "100"), (1e-4, "0.0001"),
                                         (1.0 / 3.0, "0.333333333333333"), (-2.0, "-2"), (1e20, "1e+20")])
def test_format_number(value, text):
    assert format_number(value) == text
