"""What a long run tells the terminal: tqdm progress bars (silent when stderr is not a
terminal), one-line warnings, and the check for a Ctrl-C that was swallowed on the way.

A Ctrl-C raised while a C library calls back into Python (numba loading its cache through
llvmlite's ctypes callback) is printed and dropped, and the run would go on; the SIGINT
handler of :func:`powderwaves.cli.run_cli` therefore also marks it here
(:func:`mark_interrupt`), and :func:`check_interrupt` (called by every bar's update) raises
it again at the next chance.
"""
from __future__ import annotations

import sys
import time

_pending = False


def mark_interrupt(pending: bool = True) -> None:
    """Remember (or, with False, forget) a Ctrl-C for :func:`check_interrupt`."""
    global _pending
    _pending = bool(pending)


def check_interrupt() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C arrived that was swallowed on the way (called by
    the progress bars, so every long loop that reports progress checks it)."""
    if _pending:
        raise KeyboardInterrupt


def warn(message: str) -> None:
    """One ``warning: ...`` line on stderr."""
    sys.stderr.write("warning: " + " ".join(str(message).split()) + "\n")
    sys.stderr.flush()



def progress(total=None, desc: str = "", disable: bool | None = None, **kw):
    """A tqdm progress bar that is silent when stderr is not a terminal (or when disable=True).

    With a known ``total`` it shows the count, the percentage and the estimated time left."""
    from tqdm.auto import tqdm

    class _Bar(tqdm):
        def update(self, n=1):
            check_interrupt()
            return super().update(n)

    if disable is None:
        disable = not sys.stderr.isatty()
    return _Bar(total=total, desc=desc, disable=disable, leave=False, dynamic_ncols=True, **kw)


def progress_iter(items, desc: str = "", disable: bool | None = None):
    """Iterate over ``items`` (a sweep of known length) with a :func:`progress` bar: the
    item shown, k of n, the time left; checks for a swallowed Ctrl-C between items."""
    items = list(items)
    with progress(total=len(items), desc=desc, disable=disable) as bar:
        for it in items:
            bar.set_postfix_str(str(it))
            yield it
            bar.update(1)


class StageProgress:
    """Progress of a run made of a known list of stages of unknown length (a pressure ladder).

    The bar counts the stages (``stage_done``), so it shows stage k of n, the percentage and
    an estimate of the time left; the steps inside the stage (``update``) and the run's own
    status text (``set_postfix_str``) follow as the postfix. It has the ``update`` /
    ``set_postfix_str`` / ``close`` methods of a tqdm bar, so it can be passed where one is.
    Silent off a terminal, as :func:`progress`."""

    def __init__(self, stages: "list[str]", desc: str = "", disable: bool | None = None, interval: float = 0.5):
        self.stages = list(stages)
        self.bar = progress(total=len(self.stages), desc=desc, disable=disable, unit="stage")
        self.desc = desc
        self.steps = 0
        self.status = ""
        self.interval = interval
        self._shown = 0.0
        self._describe()

    def _describe(self) -> None:
        k = min(self.bar.n, len(self.stages) - 1)
        if self.stages:
            self.bar.set_description_str(f"{self.desc} {self.stages[k]}".strip(), refresh=False)

    def _refresh(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._shown >= self.interval:
            self.bar.set_postfix_str(f"steps={self.steps} {self.status}".strip(), refresh=True)
            self._shown = now

    def update(self, n: int = 1) -> None:
        """``n`` more steps inside the current stage."""
        check_interrupt()
        self.steps += int(n)
        self._refresh()

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        self.status = str(s)

    def stage_done(self, done: int | None = None) -> None:
        """A stage ended; ``done``: the number of stages now done (default one more)."""
        n = self.bar.n + 1 if done is None else int(done)
        self.bar.update(max(0, min(n, len(self.stages)) - self.bar.n))
        self._describe()
        self._refresh(force=True)

    def close(self) -> None:
        self.bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

