"""Messages that arrive broken are never dropped in silence (issue #28): each one that fails to
decode, or carries another schema or version, is logged at WARNING with its key and the reason.
A flood of them is summarised: at most one line per key a second, with how many more came."""

from __future__ import annotations

import logging
import time

__all__ = ["WireFaults"]


class WireFaults:
    """Counts and logs the undecodable messages one service received, per key."""

    def __init__(self, logger: logging.Logger, every: float = 1.0) -> None:
        self.log, self.every = logger, every
        self.count = 0
        self._quiet: dict[str, tuple[float, int]] = {}  # key → (last line's time, messages since)

    def __call__(self, key: str, reason: object) -> None:
        self.count += 1
        now = time.monotonic()
        last, since = self._quiet.get(key, (-self.every, 0))
        if now - last < self.every:
            self._quiet[key] = (last, since + 1)
            return
        more = f" (and {since} more on this key since the last line)" if since else ""
        self.log.warning("a message on %s did not decode: %s%s", key, reason, more)
        self._quiet[key] = (now, 0)
