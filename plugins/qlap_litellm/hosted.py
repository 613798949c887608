"""The ``openai`` backend: any litellm model at its provider (``gpt-4o`` by default), with the
key stored for the provider or in its environment variable, and Whisper for ``--speech``."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any, ClassVar

from qlap_cli.api import MissingKeyError, QlapError, resolve_key
from qlap_litellm.backend import LiteLLMBackend
from qlap_litellm.settings import check_api_base, check_header_value, key_env_vars, provider_of
from qlap_litellm.state import STATE


class OpenAIBackend(LiteLLMBackend):
    """Any litellm model (``gpt-4o`` by default, ``--model anthropic/...`` works too).

    The key is the one stored for the model's provider (``qlap keys set openai``), else the
    provider's environment variable (``OPENAI_API_KEY``, ...); a missing key fails here, before
    any episode starts.
    """

    name: ClassVar[str] = "openai"
    default_model: ClassVar[str] = "gpt-4o"
    transcription_model: ClassVar[str] = "whisper-1"

    def __init__(
        self,
        *,
        model: str | None = None,
        api_base: str | None = None,
        offline: bool = False,
        **transport: Any,
    ) -> None:
        """``transport``: ``cache_dir``, ``use_cache``, ``timeout``, ``max_retries``, ``backoff``
        (see :class:`LiteLLMBackend`)."""
        model = model or self.default_model
        api_base = check_api_base(api_base)
        self.provider = provider_of(model)
        api_key = resolve_key(self.provider, key_env_vars(self.provider))
        if api_key is not None:
            check_header_value(api_key, f"the API key for {self.provider}")
        if api_key is None and not offline:
            env = STATE.litellm(self.name).validate_environment(model=model)
            # Providers with credentials other than one key (AWS, Vertex) pass this check.
            if not env.get("keys_in_environment") and env.get("missing_keys"):
                raise MissingKeyError(self.name, self.provider, env["missing_keys"])
        super().__init__(
            model=model,
            api_base=api_base,
            api_key=api_key,
            offline=offline,
            **transport,
        )

    def transcribe(self, path: str | Path) -> str:
        """The words spoken in the audio file ``path`` (Whisper through litellm, cached)."""
        path = Path(path)
        try:
            audio = path.read_bytes()
        except OSError as err:
            raise QlapError(f"--audio {path}: cannot read the file ({err.strerror})") from None
        # Whisper is OpenAI's, whatever provider serves the chat model.
        same = self.provider == "openai"
        api_key = self._api_key if same else resolve_key("openai", ("OPENAI_API_KEY",))
        if api_key is None and not self.offline:
            raise MissingKeyError(f"{self.name} (speech)", "openai", ["OPENAI_API_KEY"])
        request = {
            "kind": "transcription",
            "model": self.transcription_model,
            "audio_sha256": hashlib.sha256(audio).hexdigest(),
        }

        def call() -> str:
            response = STATE.litellm(self.name).transcription(
                model=self.transcription_model,
                file=(path.name, audio),
                api_key=api_key,
                api_base=self.api_base if same else None,
                timeout=self.timeout,
                max_retries=0,
                client=self._client() if same else None,
            )
            return str(getattr(response, "text", "") or "")

        # An empty transcript is an error, never a cached answer.
        return self._cached("transcription", request, call, store=lambda t: bool(t.strip())).strip()

    def provider_label(self) -> str:
        return self.provider

    def key_fix(self) -> str:
        env = " or ".join(key_env_vars(self.provider))
        return f"check {env}, or run `qlap keys set {self.provider}`"
