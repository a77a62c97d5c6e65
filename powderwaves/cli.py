"""Shared command-line plumbing: one-line errors, exit statuses, ``--json`` output, Ctrl-C.

Every CLI of the project (``python -m dem``, ``python -m cosserat``, ``python -m compare``)
goes through :func:`run_cli`, so that

- bad input gives one line on stderr and exit status 2, never a traceback;
- a run that ends unconverged (:class:`~powderwaves.errors.Unconverged`) gives one line
  and exit status 3, unless the command was given ``--accept-unconverged``;
- Ctrl-C gives one line (what the command registered with :func:`interrupt_hint`: where
  its checkpoint is and the command that resumes) and exit status 130;
- ``--json`` prints one JSON object as the last line of stdout.

Only command-line modules (a package's ``cli``, ``commands``, ``__main__``) import this one;
library code writes its files with :mod:`powderwaves.files` and reports with
:mod:`powderwaves.progress`.
"""
from __future__ import annotations

import os
import sys
from typing import Callable

from .errors import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_UNCONVERGED, InputError, Unconverged
from .files import dumps
from .progress import check_interrupt, mark_interrupt, warn


def plain(text: str) -> str:
    """Docstring text for ``--help``: reST markup removed (````x```` and :role:`x` become x)."""
    import re

    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", str(text))
    return text.replace("``", "").replace("`", "")


def emit_json(obj) -> None:
    """Print ``obj`` as one JSON line on stdout (the last line of a ``--json`` command)."""
    sys.stdout.write(dumps(obj) + "\n")
    sys.stdout.flush()


def fail(message: str, status: int = EXIT_BAD_INPUT, prefix: str = "error") -> "None":
    """Print a one-line message (``prefix: message``) to stderr and exit with ``status``."""
    first = " ".join(str(message).split())
    sys.stderr.write(f"{prefix}: {first}\n")
    sys.stderr.flush()
    raise SystemExit(status)


_hint: "str | Callable[[], str] | None" = None


def interrupt_hint(hint: "str | Callable[[], str] | None") -> None:
    """Register what Ctrl-C prints (instead of a traceback) for the running command.

    ``hint`` is a text or a function returning it, evaluated at the interruption (so it can
    say whether a checkpoint exists yet), e.g. ``"checkpoint kept in X.ckpt.h5; resume with:
    python -m dem pack ... --resume"``. None clears it."""
    global _hint
    _hint = hint


def resume_hint(checkpoint: "str | os.PathLike", prog: str, flag: str = "--resume") -> "Callable[[], str]":
    """An :func:`interrupt_hint` for a command that keeps a checkpoint file: says where it is
    and repeats the command line (``prog`` + this process's arguments) with ``flag``."""
    import shlex

    argv = list(sys.argv[1:])
    cmd = " ".join([prog, shlex.join(argv)] + ([] if flag in argv else [flag]))

    def hint() -> str:
        if os.path.exists(checkpoint):
            return f"checkpoint kept in {checkpoint}; resume with: {cmd}"
        return f"no checkpoint written yet ({checkpoint}); nothing to resume"

    return hint


def _on_sigint(signum, frame):
    # remembered as well as raised: a KeyboardInterrupt raised while a C library calls back
    # into Python (numba loading its cache through llvmlite's ctypes callback) is printed and
    # dropped, and the run would go on; check_interrupt() raises it again at the next chance
    mark_interrupt()
    raise KeyboardInterrupt


def _interrupted() -> None:
    hint = _hint
    if callable(hint):
        try:
            hint = hint()
        except Exception:  # noqa: BLE001 - the hint must never hide the interruption
            hint = None
    # without a hint the command keeps nothing: every output is written atomically at the end
    fail(hint or "Ctrl-C, no output written", status=EXIT_INTERRUPTED, prefix="interrupted")


def _is_interrupt(e: BaseException) -> bool:
    """Ctrl-C, also when it arrived inside a compiled (numba) call, which then reports
    ``SystemError: ... returned a result with an exception set`` with the KeyboardInterrupt
    as its context."""
    seen = set()
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return True
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return False


def run_cli(main: Callable[[list[str] | None], int | None], argv: list[str] | None = None) -> int:
    """Run ``main(argv)``; map its endings to one line on stderr and an exit status.

    InputError and missing/unreadable files (OSError with a file name): exit 2;
    Unconverged: exit 3; Ctrl-C (KeyboardInterrupt, also wrapped in a SystemError by a
    compiled kernel): exit 130 with the registered :func:`interrupt_hint`. Anything else
    is a bug and keeps its traceback.
    """
    import signal

    mark_interrupt(False)
    try:
        own = signal.getsignal(signal.SIGINT) is signal.default_int_handler
        if own:
            signal.signal(signal.SIGINT, _on_sigint)
    except ValueError:  # not the main thread: leave signals alone
        own = False
    unraisable = sys.unraisablehook

    def quiet_interrupt(u):  # a swallowed Ctrl-C (see _on_sigint) is raised again, not printed
        if not (u.exc_type is not None and issubclass(u.exc_type, KeyboardInterrupt)):
            unraisable(u)

    sys.unraisablehook = quiet_interrupt
    try:
        rc = main(argv)
        return int(rc or 0)
    except InputError as e:
        fail(str(e))
    except Unconverged as e:
        fail(str(e), status=EXIT_UNCONVERGED, prefix="unconverged")
    except KeyboardInterrupt:
        _interrupted()
    except SystemError as e:
        if not _is_interrupt(e):
            raise
        _interrupted()
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as e:
        fail(f"{e.strerror or e}: {e.filename}" if getattr(e, "filename", None) else str(e))
    finally:
        interrupt_hint(None)
        mark_interrupt(False)
        sys.unraisablehook = unraisable
        if own:
            signal.signal(signal.SIGINT, signal.default_int_handler)
    return 0


def add_accept_unconverged(p) -> None:
    """The ``--accept-unconverged`` option of a command that can end unconverged."""
    p.add_argument("--accept-unconverged", action="store_true",
                   help="exit with status 0 when a stage, rung or sweep item ended unconverged at its "
                        "step cap (still reported in the summary and on stderr; default: exit status 3)")


def check_converged(unconverged: "list[str]", accept: bool, what: str) -> None:
    """End a run whose items ``unconverged`` (names, e.g. ["rung 0 (P*=0.01)"]) did not converge:
    raise :class:`Unconverged` (exit 3), or with ``accept`` only warn on stderr.
    Call it after the output is written and the summary printed."""
    if not unconverged:
        return
    msg = f"{what}: {', '.join(unconverged)} ended unconverged at the step cap"
    if accept:
        warn(msg + " (accepted: --accept-unconverged)")
        return
    raise Unconverged(msg + " (the output is written; --accept-unconverged exits 0)")
