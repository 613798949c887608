"""The ``openai`` and ``local`` language backends, through litellm (imported on first use)."""

from __future__ import annotations

from qlap_cli.api import hookimpl


@hookimpl
def register_llm_backends(register):
    register(
        "openai",
        "qlap_litellm.hosted:OpenAIBackend",
        extra="llm",
        description="any litellm model (default gpt-4o); key from OPENAI_API_KEY or qlap keys",
    )
    register(
        "local",
        "qlap_litellm.local:LocalBackend",
        extra="llm",
        description="an OpenAI-compatible server (default Ollama at http://127.0.0.1:11434/v1)",
    )
