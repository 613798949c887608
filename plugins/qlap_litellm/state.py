"""What the litellm backends keep in a process, in one object: :data:`STATE`.

A backend's settings never change after construction, so one backend object may serve many
episodes in parallel threads; what it learns about an endpoint is shared by every backend in
the process instead: the reply dialect the endpoint accepted, what the start-up probe found,
and the circuit breaker's count of failed attempts. ``STATE.reset()`` forgets all of it (a new
server may now listen where an old one did; each test starts from it). A sweep's forked workers
inherit what their parent learnt.
"""

from __future__ import annotations

import logging
import os
import threading
import warnings
from contextvars import ContextVar
from typing import TYPE_CHECKING, Any

from qlap_cli.api import MissingExtraError
from qlap_litellm.breaker import CircuitBreaker

if TYPE_CHECKING:
    from qlap_litellm.local import ServerInfo


class BackendState:
    """Everything the litellm backends of one process share (thread-safe where threads meet)."""

    def __init__(self) -> None:
        #: The reply dialect each endpoint (api_base, or the provider) was seen to accept.
        self.dialects: dict[str, str] = {}
        #: Probe results by (api_base, model).
        self.probes: dict[tuple[str, str], ServerInfo] = {}
        #: Failed attempts in a row, per endpoint.
        self.breaker = CircuitBreaker()
        #: The calls made inside the current stage: one list per thread or context, never
        #: shared, so it is never reset either.
        self.calls: ContextVar[list[dict[str, Any]] | None] = ContextVar(
            "qlap_litellm_calls", default=None
        )
        self._litellm: Any = None
        self.dialect_lock = threading.Lock()
        self._import_lock = threading.Lock()

    def reset(self) -> None:
        """Forget every accepted reply dialect, probe result and breaker count (litellm, once
        imported, stays imported)."""
        with self.dialect_lock:
            self.dialects.clear()
        self.probes.clear()
        self.breaker.reset()

    def after_fork(self) -> None:
        """A forked worker keeps what its parent learnt, but not a lock another thread held."""
        self.dialect_lock = threading.Lock()
        self._import_lock = threading.Lock()
        self.breaker.after_fork()

    def litellm(self, backend: str) -> Any:
        """litellm, imported once, quietly, without its network price-map download; a missing
        one is a one-line error naming the ``llm`` extra and ``backend``."""
        with self._import_lock:
            if self._litellm is None:
                os.environ.setdefault("LITELLM_LOCAL_MODEL_COST_MAP", "True")
                # litellm's pydantic models warn about ReadOnly fields on every first use.
                warnings.filterwarnings(
                    "ignore", message=r".*`ReadOnly` qualifier", category=UserWarning
                )
                try:
                    import litellm
                except ModuleNotFoundError as err:
                    raise MissingExtraError(
                        f"language backend '{backend}'", err.name or "litellm", "llm"
                    ) from None
                litellm.telemetry = False
                litellm.suppress_debug_info = True
                litellm.turn_off_message_logging = True
                for name in ("LiteLLM", "LiteLLM Router", "LiteLLM Proxy", "httpx"):
                    logging.getLogger(name).setLevel(logging.CRITICAL)
                self._litellm = litellm
        return self._litellm


#: The one state of this process's litellm backends.
STATE = BackendState()

if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=STATE.after_fork)
