"""The backbone seam: an async chat model.

Messages are OpenAI chat messages: {"role": ..., "content": str | [parts]} where a part is
{"type": "text", "text": ...} or {"type": "image_url", "image_url": {"url": "data:image/jpeg;base64,..."}}.
Every backbone (litellm providers, the offline heuristic) speaks this one format, so the
heuristic sees exactly what a VLM would see.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from navharness.usage import Usage

Message = dict[str, Any]


class BackboneError(RuntimeError):
    """A call that failed after the backbone's own retries; `usage` holds what the attempts cost."""

    def __init__(self, message: str, usage: Usage | None = None, retries: int = 0):
        super().__init__(message)
        self.usage = usage or Usage(complete=False)
        self.retries = retries


@dataclass
class Completion:
    text: str
    usage: Usage  # summed over every attempt of this call, retries included
    retries: int = 0  # transport-level retries (429, 5xx, timeouts) inside this call
    latency_s: float = 0.0
    model: str = ""
    cached_response: bool = False  # served from the on-disk response cache
    finish_reason: str = ""  # "length" when the reply was cut at max_tokens
    tool_calls: list[dict[str, Any]] = field(default_factory=list)  # OpenAI-format tool calls, if any


class Backbone(Protocol):
    model: str

    async def complete(
        self,
        messages: list[Message],
        *,
        tools: list[dict[str, Any]] | None = None,
        temperature: float | None = None,
        seed: int | None = None,
    ) -> Completion:
        """One logical call. Raises BackboneError when it finally fails."""
        ...

    async def aclose(self) -> None: ...
