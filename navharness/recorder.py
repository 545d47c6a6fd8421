"""Per-episode records: every model call, every external decision, compression events.

Every call goes to `calls.jsonl` at once (through the run's writer) and into the episode's
trace; the episode's accounting is derived from these same records, so the two can never
disagree. Accounting follows the paper's appendix: I_e, C_e and T_e = sum(I_j + O_j) over
all agents' calls, retries included; Image/Dec and Text/Dec divide all input images and
text characters by the number of external decisions (Visuomotor calls).
"""

from __future__ import annotations

import dataclasses
import enum
from typing import Any, Callable

from navharness.usage import Usage

USAGE_KEYS = ("input_tokens", "cached_tokens", "cache_write_tokens", "output_tokens", "reasoning_tokens", "total_tokens")


def to_jsonable(value: Any) -> Any:
    """Dataclasses, enums and containers as plain JSON values."""
    if value is None or type(value) in (str, int, float, bool):  # the common case, first
        return value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return value.item()
    return value


class EpisodeRecorder:
    def __init__(self, episode_id: str, attempt_id: str, write_call: Callable[[dict], None] | None = None):
        self.episode_id = episode_id
        self.attempt_id = attempt_id
        self._write_call = write_call
        self.calls: list[dict[str, Any]] = []  # the calls.jsonl records of this episode
        self.trace: list[dict[str, Any]] = []  # calls with their full context, and events
        self.decisions: list[dict[str, Any]] = []  # one per external decision
        self._compressed_since_decision = False

    def call(self, *, role: str, usage: Usage, retries: int, latency_s: float, error: str | None,
             images: int, text_chars: int, attempt: int = 0, sample: int = 0, t: int = 0,
             goal=None, feedback=None, memory=None, frames: list[int] | None = None,
             reply: str = "", parsed: Any = None, replayed: bool = False, finish_reason: str = "") -> None:
        record = {
            "episode_id": self.episode_id,
            "attempt_id": self.attempt_id,
            "call": len(self.calls),
            "role": role,
            "t": t,
            "attempt": attempt,
            "sample": sample,
            **{k: getattr(usage, k) if k != "total_tokens" else usage.total_tokens for k in USAGE_KEYS},
            "cost": usage.cost,
            "usage_complete": usage.complete,
            "images": images,
            "text_chars": text_chars,
            "latency_s": round(latency_s, 4),
            "retries": retries,
            "error": error,
            "replayed": replayed,  # served from the response cache: no request was made
            "finish_reason": finish_reason,
        }
        self.calls.append(record)
        if self._write_call is not None:
            self._write_call(record)
        self.trace.append({
            "kind": "call",
            **record,
            "goal": to_jsonable(goal),
            "feedback": to_jsonable(feedback),
            "memory": memory.snapshot() if memory is not None else None,
            "frames": list(frames or []),
            "reply": reply[:4000],
            "parsed": to_jsonable(parsed),
            "raw_usage": usage.raw,
        })

    def decision(self, t: int) -> None:
        """An external decision just happened: its input tokens are the Visuomotor call(s) since the last one."""
        start = self.decisions[-1]["last_call"] + 1 if self.decisions else 0
        own = [c for c in self.calls[start:] if c["role"] == "visuomotor"]
        self.decisions.append({
            "decision": len(self.decisions),
            "t": t,
            "input_tokens": sum(c["input_tokens"] for c in own),
            "after_compression": self._compressed_since_decision,
            "last_call": len(self.calls) - 1,
        })
        self._compressed_since_decision = False

    def event(self, kind: str, **data: Any) -> None:
        if kind == "compression":
            self._compressed_since_decision = True
        self.trace.append({"kind": kind, **to_jsonable(data)})

    def totals(self) -> dict[str, Any]:
        """Episode accounting from the call records."""
        n_decisions = len(self.decisions)
        tokens = {k: sum(c[k] for c in self.calls) for k in USAGE_KEYS}
        by_role: dict[str, dict[str, Any]] = {}
        for c in self.calls:
            r = by_role.setdefault(c["role"], {"calls": 0, **{k: 0 for k in USAGE_KEYS}, "cost": 0.0})
            r["calls"] += 1
            r["cost"] += c["cost"]
            for k in USAGE_KEYS:
                r[k] += c[k]
        images = sum(c["images"] for c in self.calls)
        chars = sum(c["text_chars"] for c in self.calls)
        return {
            **tokens,
            "cost": sum(c["cost"] for c in self.calls),
            "usage_complete": all(c["usage_complete"] for c in self.calls),
            "calls": len(self.calls),
            "failed_calls": sum(1 for c in self.calls if c["error"]),
            "retries": sum(c["retries"] for c in self.calls) + sum(1 for c in self.calls if c["attempt"] > 0),
            "decisions": n_decisions,
            "images": images,
            "text_chars": chars,
            "images_per_decision": images / n_decisions if n_decisions else 0.0,
            "text_chars_per_decision": chars / n_decisions if n_decisions else 0.0,
            "by_role": by_role,
            "input_per_decision": [
                {k: d[k] for k in ("decision", "t", "input_tokens", "after_compression")} for d in self.decisions
            ],
        }
