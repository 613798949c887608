"""A circuit breaker per endpoint: after N attempts in a row failed, stop calling it a while.

A sweep against a dead server would otherwise spend every correction's full retry budget
(seconds to minutes) before falling back. Once the breaker is open, requests to that endpoint
fail at once, so the remaining corrections fall back and their rows are marked ``degraded``
quickly; a rerun retries them. After :data:`COOLDOWN_S` one attempt is let through again, and
a success closes the breaker.

Every litellm backend of a process shares one breaker, ``qlap_litellm.state.STATE.breaker``.
In a sweep, each worker process counts its own failures, so at most (workers × N) attempts
fail before every worker stops calling. Workers run in parallel, so that costs no more wall
time than one worker's N.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

COOLDOWN_S = 30.0


@dataclass
class _State:
    failures: int = 0
    opened_at: float | None = None
    last: str = ""


class CircuitBreaker:
    """Counts consecutive failed attempts per endpoint (thread-safe)."""

    def __init__(self, cooldown: float = COOLDOWN_S) -> None:
        self.cooldown = cooldown
        self._states: dict[str, _State] = {}
        self._lock = threading.Lock()

    def blocked(self, endpoint: str, threshold: int) -> str | None:
        """Why ``endpoint`` must not be called now, or ``None``; ``threshold`` 0 never blocks.

        A breaker open for longer than the cooldown lets one request through (and stays open
        for the others until that one has answered).
        """
        if threshold <= 0:
            return None
        with self._lock:
            state = self._states.get(endpoint)
            if state is None or state.opened_at is None:
                return None
            waited = time.monotonic() - state.opened_at
            if waited >= self.cooldown:
                state.opened_at = time.monotonic()  # this caller is the probe
                return None
            return (
                f"stopped calling it after {state.failures} failed attempts in a row "
                f"(last: {state.last}); it is tried again in {self.cooldown - waited:.0f} s"
            )

    def failed(self, endpoint: str, threshold: int, reason: str) -> None:
        with self._lock:
            state = self._states.setdefault(endpoint, _State())
            state.failures += 1
            state.last = reason
            if threshold > 0 and state.failures >= threshold:
                state.opened_at = time.monotonic()

    def succeeded(self, endpoint: str) -> None:
        with self._lock:
            self._states.pop(endpoint, None)

    def reset(self) -> None:
        """Forget every endpoint's failures."""
        with self._lock:
            self._states.clear()

    def after_fork(self) -> None:
        """A forked worker keeps what its parent learnt, but not a lock another thread held."""
        self._lock = threading.Lock()
