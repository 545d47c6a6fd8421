"""backbone=scripted: replies from a script, for tests and for replaying a fixed policy.

It records every request it receives, so tests can assert exactly what each agent saw.
A responder callable (tests) or a list of reply strings per role (config) decides the reply.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from navharness.backbone import BackboneError, Completion
from navharness.registry import register
from navharness.usage import Usage


@dataclass
class ScriptedConfig:
    name: str = "scripted"
    model: str = "scripted"
    replies: dict[str, list[str]] = field(default_factory=dict)  # role -> replies, the last one repeats


def role_of(messages: list[dict[str, Any]]) -> str:
    """The agent a request is for, read from the system prompt's role line."""
    system = messages[0]["content"] if messages and messages[0]["role"] == "system" else ""
    for role, marker in (("plan", "the Goal Agent, planning up front"), ("goal", "the Goal Agent"), ("verify", "the Verify Agent"),
                         ("visuomotor", "the Visuomotor Agent"), ("memory", "the Memory Agent"),
                         ("agent", "a single navigation agent"), ("compaction", "the context compactor")):
        if f"Your role: {marker}" in system:
            return role
    return "other"


@register("backbone", "scripted", config=ScriptedConfig)
class ScriptedBackbone:
    def __init__(self, cfg: Optional[ScriptedConfig] = None, responder: Callable[[str, list], Any] | None = None):
        self.cfg = cfg or ScriptedConfig()
        self.model = self.cfg.model
        self.responder = responder
        self.requests: list[tuple[str, list[dict[str, Any]]]] = []  # (role, messages)
        self._next: dict[str, int] = {}

    async def complete(self, messages, *, tools=None, temperature=None, seed=None) -> Completion:
        role = role_of(messages)
        self.requests.append((role, messages))
        if self.responder is not None:
            reply = self.responder(role, messages)
        else:
            script = self.cfg.replies.get(role) or ['{}']
            i = self._next.get(role, 0)
            self._next[role] = i + 1
            reply = script[min(i, len(script) - 1)]
        if isinstance(reply, BackboneError):
            raise reply
        text = reply if isinstance(reply, str) else json.dumps(reply)
        chars = sum(len(p.get("text", "")) if isinstance(p, dict) else 0
                    for m in messages for p in (m["content"] if isinstance(m["content"], list) else [{"text": m["content"]}]))
        return Completion(text=text, usage=Usage(input_tokens=chars // 4, output_tokens=len(text) // 4), model=self.model)

    async def aclose(self) -> None:
        pass
