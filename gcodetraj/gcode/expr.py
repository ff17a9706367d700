"""Expression nodes of RS274/NGC values (`[ ... ]`, `#` parameters, functions).

Every node is a small frozen dataclass with ``evaluate(params) -> float``, computed as LinuxCNC
computes it: angles in degrees, EQ/NE with an absolute tolerance, MOD never negative.
``params`` maps a parameter number (int) or a lower-case name (str) to its value; an unset
numbered parameter reads 0, as in LinuxCNC, and an unset named parameter is an error.
``str(node)`` gives a fully bracketed RS274/NGC text of the node that parses back to it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from decimal import Decimal

from gcodetraj.errors import GcodeSemanticError, SourceSpot

Params = Mapping[int | str, float]

MAX_PARAMETER = 5601  # LinuxCNC: RS274NGC_MAX_PARAMETERS - 1
EQUAL_TOLERANCE = 1e-4  # LinuxCNC TOLERANCE_EQUAL
INTEGER_TOLERANCE = 1e-4  # LinuxCNC read_integer_value: how far from an integer a value may be


def parameter_index(value: float) -> int | None:
    """The parameter number that ``value`` names, or None if it names none."""
    if not math.isfinite(value):
        return None
    nearest = round(value)
    if abs(value - nearest) > INTEGER_TOLERANCE or not 1 <= nearest <= MAX_PARAMETER:
        return None
    return int(nearest)


def format_number(value: float) -> str:
    """Shortest decimal text without an exponent (RS274/NGC has none)."""
    return format(Decimal(repr(value)), "f")


class Expr:
    """Base of the expression nodes."""

    def evaluate(self, params: Params) -> float:
        raise NotImplementedError


def as_expr(value: float | Expr) -> Expr:
    return value if isinstance(value, Expr) else Number(value)


def _finite(value: float, what: str, spot: SourceSpot) -> float:
    if not math.isfinite(value):
        raise GcodeSemanticError(f"{what} is too large", spot)
    return value


@dataclass(frozen=True)
class Number(Expr):
    value: float

    def evaluate(self, params: Params) -> float:
        return self.value

    def __str__(self) -> str:
        return format_number(self.value)


@dataclass(frozen=True)
class Parameter(Expr):
    """``#12`` (key 12), ``#<name>`` (key "name") or ``##1`` / ``#[...]`` (key an Expr)."""

    key: int | str | Expr
    spot: SourceSpot

    def evaluate(self, params: Params) -> float:
        key = self.key
        if isinstance(key, Expr):
            number = key.evaluate(params)
            key = parameter_index(number)
            if key is None:
                raise GcodeSemanticError(
                    f"parameter number must be an integer from 1 to {MAX_PARAMETER}"
                    f" (got {format_number(number)})", self.spot)
        if isinstance(key, str):
            if key not in params:
                raise GcodeSemanticError(f"named parameter #<{key}> is not defined", self.spot)
            return params[key]
        return params.get(key, 0.0)

    def __str__(self) -> str:
        return f"#<{self.key}>" if isinstance(self.key, str) else f"#{self.key}"


@dataclass(frozen=True)
class Negate(Expr):
    operand: Expr

    def evaluate(self, params: Params) -> float:
        return -self.operand.evaluate(params)

    def __str__(self) -> str:
        return f"-{self.operand}"


def _check(ok: Callable[[float], bool], message: str, f: Callable[[float], float]):
    """A function that refuses arguments outside its domain with ``message``."""

    def checked(x: float) -> float:
        if not ok(x):
            raise ValueError(message)
        return f(x)

    return checked


def _round_half_away(x: float) -> float:
    # LinuxCNC: (int)(x + (x < 0 ? -0.5 : 0.5))
    return float(math.trunc(x + (-0.5 if x < 0.0 else 0.5)))


def _unit_range(x: float) -> bool:
    return -1.0 <= x <= 1.0


_FUNCTIONS: dict[str, Callable[[float], float]] = {
    "ABS": abs,
    "ACOS": _check(_unit_range, "argument to ACOS must be between -1 and 1",
                   lambda x: math.degrees(math.acos(x))),
    "ASIN": _check(_unit_range, "argument to ASIN must be between -1 and 1",
                   lambda x: math.degrees(math.asin(x))),
    "COS": lambda x: math.cos(math.radians(x)),
    "EXP": math.exp,
    "FIX": lambda x: float(math.floor(x)),
    "FUP": lambda x: float(math.ceil(x)),
    "LN": _check(lambda x: x > 0.0, "argument to LN must be positive", math.log),
    "ROUND": _round_half_away,
    "SIN": lambda x: math.sin(math.radians(x)),
    "SQRT": _check(lambda x: x >= 0.0, "argument to SQRT must not be negative", math.sqrt),
    "TAN": lambda x: math.tan(math.radians(x)),
}
FUNCTION_NAMES = frozenset(_FUNCTIONS)


@dataclass(frozen=True)
class Function(Expr):
    name: str  # upper case, one of FUNCTION_NAMES
    arg: Expr
    spot: SourceSpot

    def evaluate(self, params: Params) -> float:
        x = self.arg.evaluate(params)
        try:
            result = _FUNCTIONS[self.name](x)
        except ValueError as e:
            raise GcodeSemanticError(f"{e} (got {format_number(x)})", self.spot) from None
        except OverflowError:
            result = math.inf
        return _finite(result, f"{self.name}[{format_number(x)}]", self.spot)

    def __str__(self) -> str:
        return f"{self.name}[{self.arg}]"


@dataclass(frozen=True)
class Atan(Expr):
    """``ATAN[y]/[x]``: the angle of (x, y) in degrees, -180 to 180."""

    y: Expr
    x: Expr

    def evaluate(self, params: Params) -> float:
        return math.degrees(math.atan2(self.y.evaluate(params), self.x.evaluate(params)))

    def __str__(self) -> str:
        return f"ATAN[{self.y}]/[{self.x}]"


@dataclass(frozen=True)
class Exists(Expr):
    """``EXISTS[#<name>]``: 1 if the parameter is set, else 0; ``EXISTS[#n]``: 1 if n is a
    parameter number (1 to 5601), else 0, as LinuxCNC (n must be an integer)."""

    param: Parameter

    def evaluate(self, params: Params) -> float:
        key = self.param.key
        if isinstance(key, str):
            return float(key in params)
        if isinstance(key, Expr):
            number = key.evaluate(params)
            if not math.isfinite(number) or abs(number - round(number)) > INTEGER_TOLERANCE:
                raise GcodeSemanticError(f"a parameter number must be an integer (got "
                                         f"{format_number(number)})", self.param.spot)
            key = round(number)
        return float(1 <= key <= MAX_PARAMETER)

    def __str__(self) -> str:
        return f"EXISTS[{self.param}]"


def _divide(a: float, b: float) -> float:
    if b == 0.0:
        raise ZeroDivisionError
    return a / b


def _modulo(a: float, b: float) -> float:
    if b == 0.0:
        raise ZeroDivisionError
    r = math.fmod(a, b)
    return r + abs(b) if r < 0.0 else r  # LinuxCNC: MOD is never negative


def _power(a: float, b: float) -> float:
    if a < 0.0 and b != math.floor(b):
        raise ValueError("a negative number cannot be raised to a non-integer power")
    return a**b  # 0 ** negative raises ZeroDivisionError


_OPERATORS: dict[str, Callable[[float, float], float]] = {
    "**": _power,
    "*": lambda a, b: a * b,
    "/": _divide,
    "MOD": _modulo,
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "EQ": lambda a, b: float(abs(a - b) < EQUAL_TOLERANCE),
    "NE": lambda a, b: float(abs(a - b) >= EQUAL_TOLERANCE),
    "GT": lambda a, b: float(a > b),
    "GE": lambda a, b: float(a >= b),
    "LT": lambda a, b: float(a < b),
    "LE": lambda a, b: float(a <= b),
    "AND": lambda a, b: float(a != 0.0 and b != 0.0),
    "OR": lambda a, b: float(a != 0.0 or b != 0.0),
    "XOR": lambda a, b: float((a != 0.0) != (b != 0.0)),
}
OPERATORS = frozenset(_OPERATORS)


@dataclass(frozen=True)
class Binary(Expr):
    op: str  # one of OPERATORS, words in upper case
    left: Expr
    right: Expr
    spot: SourceSpot

    def evaluate(self, params: Params) -> float:
        a = self.left.evaluate(params)
        b = self.right.evaluate(params)
        try:
            result = _OPERATORS[self.op](a, b)
        except ZeroDivisionError:
            raise GcodeSemanticError(f"division by zero in '{self.op}'", self.spot) from None
        except ValueError as e:
            raise GcodeSemanticError(str(e), self.spot) from None
        except OverflowError:
            result = math.inf
        return _finite(result, f"the result of '{self.op}'", self.spot)

    def __str__(self) -> str:
        return f"[{self.left} {self.op} {self.right}]"
