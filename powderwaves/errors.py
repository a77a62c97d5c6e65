"""Bad user input: the one exception every command reports as one line (exit status 2),
and the validators that raise it. numpy-free, importable by every package."""
from __future__ import annotations

import math

EXIT_BAD_INPUT = 2


class InputError(ValueError):
    """Bad user input (parameters, files, options). Reported as one line, exit status 2."""


def require(cond: bool, message: str) -> None:
    """Raise :class:`InputError` with ``message`` unless ``cond``."""
    if not cond:
        raise InputError(message)


def positive(name: str, value: float) -> float:
    """Validate a strictly positive finite number."""
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{name} must be a positive number, got {value!r}")
    return v


def nonnegative(name: str, value: float) -> float:
    """Validate a non-negative finite number."""
    v = float(value)
    if not (math.isfinite(v) and v >= 0):
        raise InputError(f"{name} must be a non-negative number, got {value!r}")
    return v


def float_list(text: str, name: str = "value") -> list[float]:
    """Parse ``"1,2,3"`` into floats, with a one-line error on bad input."""
    try:
        vals = [float(s) for s in str(text).split(",") if s.strip()]
    except ValueError:
        raise InputError(f"{name}: cannot parse {text!r} as a comma-separated list of numbers")
    if not vals:
        raise InputError(f"{name}: empty list")
    return vals
