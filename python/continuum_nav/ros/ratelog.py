"""Rate-limited logging for the nodes: a flood of bad messages costs one line per kind per period.

Pure Python, no rclpy: the logger is anything with ``warning`` and ``info`` (rclpy's
``RcutilsLogger``, or a test double), so the policy is testable without ROS.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

__all__ = ["RateLimitedLog"]


class RateLimitedLog:
    """At most one line per ``key`` every ``period`` seconds; the next line says how many were
    suppressed in between.

    Args:
        logger: has ``warning(str)`` (and ``info(str)``).
        period: seconds between two lines of one key (> 0).
        clock: monotonic seconds (injectable for tests).
    """

    def __init__(self, logger: Any, period: float = 10.0, clock: Callable[[], float] = time.monotonic):
        if not period > 0.0:
            raise ValueError(f"period: expected seconds > 0, got {period!r}")
        self.logger = logger
        self.period = float(period)
        self.clock = clock
        self._last: dict[Any, float] = {}
        self._suppressed: dict[Any, int] = {}

    def report(self, key: Any, text: str) -> bool:
        """Logs ``text`` unless ``key`` was logged less than ``period`` ago; True when logged."""
        now = self.clock()
        last = self._last.get(key)
        if last is not None and now - last < self.period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        n = self._suppressed.pop(key, 0)
        self._last[key] = now
        more = f" ({n} more since the last such line)" if n else ""
        self.logger.warning(f"{text}{more} (logged at most once per {self.period:g} s per kind)")
        return True
