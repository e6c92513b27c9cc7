"""Progress on standard error: a tqdm bar on a terminal, plain lines otherwise (a log or a pipe
reads a carriage-return bar as one endless line)."""

from __future__ import annotations

import sys
import time
from typing import Any

LINE_EVERY_S = 30.0
LINE_EVERY_FRACTION = 0.1


def progress(total: int, desc: str, unit: str = "it", enabled: bool = True, initial: int = 0):
    """An object with tqdm's update, set_postfix and close."""
    if enabled and sys.stderr.isatty():
        from tqdm import tqdm

        return tqdm(total=total, desc=desc, unit=unit, initial=initial)
    return LineProgress(total, desc, unit, enabled, initial)


class LineProgress:
    """A line ``desc: n/total unit (p%) postfix`` every tenth of the way or 30 s, and at
    the end."""

    def __init__(self, total: int, desc: str, unit: str, enabled: bool, initial: int) -> None:
        self.total, self.desc, self.unit, self.enabled = total, desc, unit, enabled
        self.n = initial
        self.postfix = ""
        self._last_t = time.monotonic()
        self._last_n = initial

    def set_postfix(self, values: dict[str, Any] | None = None, **kwargs: Any) -> None:
        items = {**(values or {}), **kwargs}
        self.postfix = ", ".join(f"{k}={v}" for k, v in items.items())

    def update(self, n: int = 1) -> None:
        self.n += n
        step = max(1, int(self.total * LINE_EVERY_FRACTION)) if self.total else 1
        if self.n - self._last_n >= step or time.monotonic() - self._last_t >= LINE_EVERY_S:
            self._line()

    def close(self) -> None:
        if self.n != self._last_n:
            self._line()

    def _line(self) -> None:
        self._last_t, self._last_n = time.monotonic(), self.n
        if not self.enabled:
            return
        share = f" ({100 * self.n / self.total:.0f}%)" if self.total else ""
        tail = f" {self.postfix}" if self.postfix else ""
        print(
            f"{self.desc}: {self.n}/{self.total} {self.unit}{share}{tail}",
            file=sys.stderr,
            flush=True,
        )
