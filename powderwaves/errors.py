"""Bad user input and unconverged runs: the exceptions every command reports as one line,
the exit statuses, and the validators. numpy-free, importable by every package.

Exit statuses of every command (``python -m dem``, ``cosserat``, ``compare``):
0 success; 2 bad input (:class:`InputError`, and argparse's own refusals); 3 a run that
ended unconverged (:class:`Unconverged`; the output is written and says so); 130
interrupted (Ctrl-C). Anything else (1, with a traceback) is a bug.
"""
from __future__ import annotations

import math

EXIT_BAD_INPUT = 2
EXIT_UNCONVERGED = 3
EXIT_INTERRUPTED = 130


class InputError(ValueError):
    """Bad user input (parameters, files, options). Reported as one line, exit status 2."""


class Unconverged(RuntimeError):
    """A run ended with a stage, a ladder rung or a sweep item unconverged (at its step cap).

    The command has written its output (which records the convergence) before raising it;
    reported as one line on stderr, exit status 3, unless the command was given
    ``--accept-unconverged``."""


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
