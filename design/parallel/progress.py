"""Progress of long runs as people read it: a tqdm bar (count, rate, time left) on a
terminal, plain log lines otherwise (CI logs, ``make`` output piped to a file)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Count ``total`` items of work; ``update(n)`` as they finish.

    On a terminal this is a tqdm bar; elsewhere one line at the start, one about every
    ``every`` seconds or 10 % of the work, and one at the end. ``enabled=False`` prints
    nothing. Use as a context manager.
    """

    def __init__(self, total: int, label: str, unit: str = "point", enabled: bool = True, stream=None,
                 every: float = 10.0):
        self.total, self.label, self.unit, self.every = int(total), label, unit, every
        self.stream = stream or sys.stderr
        self.enabled = enabled and self.total > 0
        self.done, self._t0, self._last, self._last_done = 0, time.perf_counter(), 0.0, 0
        self._bar = None
        if self.enabled and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc=label, unit=unit, file=self.stream, dynamic_ncols=True)
        elif self.enabled:
            self._line(f"{self.total} {unit}s to do")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _line(self, text: str) -> None:
        print(f"[{self.label}] {text}", file=self.stream, flush=True)

    def update(self, n: int = 1) -> None:
        self.done += n
        if self._bar is not None:
            self._bar.update(n)
            return
        if not self.enabled:
            return
        now = time.perf_counter() - self._t0
        if now - self._last >= self.every or (self.done - self._last_done) >= max(1, self.total // 10):
            rate = self.done / now if now > 0 else 0.0
            left = (self.total - self.done) / rate if rate > 0 else float("nan")
            self._line(f"{self.done}/{self.total} {self.unit}s ({100 * self.done / self.total:.0f} %), "
                       f"{rate:.1f} {self.unit}s/s, {left:.0f} s left")
            self._last, self._last_done = now, self.done

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.enabled and self._last_done != self.done:
            self._line(f"{self.done}/{self.total} {self.unit}s in {time.perf_counter() - self._t0:.1f} s")
            self._last_done = self.done
