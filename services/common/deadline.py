"""A caller's deadline that cores check between stages, so a request past its deadline stops
working instead of finishing for nobody."""

from __future__ import annotations

import time
from dataclasses import dataclass

from graspd.schema.errors import DeadlineExceededError


@dataclass(frozen=True)
class Deadline:
    """Monotonic expiry time in seconds (time.monotonic), or None for no deadline."""

    expires_at: float | None = None

    @classmethod
    def after(cls, seconds: float | None) -> Deadline:
        return cls(None if seconds is None else time.monotonic() + max(0.0, float(seconds)))

    def capped(self, seconds: float | None) -> Deadline:
        """This deadline or ``seconds`` from now, whichever comes first (None: no cap)."""
        if seconds is None or seconds <= 0:
            return self
        cap = time.monotonic() + float(seconds)
        return Deadline(cap if self.expires_at is None else min(self.expires_at, cap))

    def remaining(self) -> float | None:
        return None if self.expires_at is None else self.expires_at - time.monotonic()

    def check(self, stage: str) -> None:
        """Raise DeadlineExceededError when the deadline has passed (``stage`` says where)."""
        left = self.remaining()
        if left is not None and left <= 0.0:
            raise DeadlineExceededError(f"deadline exceeded during {stage}")


NO_DEADLINE = Deadline()
