"""The offline ``mock`` language backend: reads the words, grounds vague ones in ΔΦ."""

from __future__ import annotations

from qlap_cli.api import hookimpl


@hookimpl
def register_llm_backends(register):
    register(
        "mock",
        "qlap_mock.backend:MockBackend",
        description="offline, deterministic interpreter of the utterance in its physical context",
    )
