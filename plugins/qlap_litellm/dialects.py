"""How a request asks for a reply that matches a JSON schema, in each server's own dialect.

The ways, most specific first: an endpoint uses the first its server accepts; a 400 or 422 to
one (or a 500 naming the reply format) moves on to the next, and the one that answered is
remembered for the endpoint (``STATE.dialects``). ``json_schema`` is OpenAI's (also vLLM,
llama-server, Ollama ≥ 0.5, LM Studio); ``json_object+schema`` llama-cpp-python's (also
llama-server); ``json_object`` is plain JSON mode; ``none`` sends no reply format at all (LM
Studio rejects ``json_object``), leaving JSON to the prompt and the reply repair.
"""

from __future__ import annotations

import re
from typing import Any

from qlap_cli.api import ReplyFormat

REPLY_DIALECTS = ("json_schema", "json_object+schema", "json_object", "none")
_FORMAT_WORDS = re.compile(r"response_format|json_schema|schema", re.IGNORECASE)


def reply_params(dialect: str, reply: ReplyFormat | None) -> dict[str, Any]:
    """The request fields that ask for ``reply`` in ``dialect`` (see :data:`REPLY_DIALECTS`)."""
    if dialect == "json_schema" and reply is not None:
        schema = {"name": reply.name, "schema": dict(reply.schema), "strict": True}
        return {"response_format": {"type": "json_schema", "json_schema": schema}}
    if dialect == "json_object+schema" and reply is not None:
        return {"response_format": {"type": "json_object", "schema": dict(reply.schema)}}
    if dialect == "none":
        return {}
    return {"response_format": {"type": "json_object"}}


def rejects_format(err: Exception) -> bool:
    """Whether ``err`` is a server refusing the reply format: a request error (400, 422), or
    a 500 whose message names it (llama-cpp-python's; other 500s are worth a retry instead)."""
    code = getattr(err, "status_code", None)
    return code in (400, 422) or (code == 500 and bool(_FORMAT_WORDS.search(str(err))))
