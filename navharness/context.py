"""Turning the navigation state into chat messages.

One renderer serves every agent, so the history reads the same everywhere and its prefix
stays stable between calls (providers cache prompt prefixes). Frames are placed as image
parts right after the line that names them, only if the image policy selected them;
every other mention says "not attached".
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from string import Template
from typing import Any

from navharness.images import FrameArchive
from navharness.types import ExecutionEvent, Feedback, Goal, HistoryEntry, Memory

PROMPTS = Path(__file__).parent / "prompts"


@lru_cache(maxsize=None)
def _template(name: str) -> Template:
    return Template((PROMPTS / f"{name}.md").read_text())


def load_prompt(name: str, **values: Any) -> str:
    """A prompt template from navharness/prompts/NAME.md (read once) with $placeholders filled."""
    return _template(name).safe_substitute(**values).strip()


def describe_entry(entry: HistoryEntry) -> str:
    """One history record as text; frames appear as {frame N} placeholders."""
    if isinstance(entry, ExecutionEvent):
        requested = _count_actions(entry.batch) or "nothing"
        lines = [
            f"[interaction {entry.t}] goal {entry.goal.index}: {entry.goal.text}",
            f"  from view {{frame {entry.frame_before}}} requested {requested}; {entry.record.describe()}; new view {{frame {entry.frame_after}}}",
        ]
        if entry.reasoning:
            lines.append(f"  Visuomotor Agent's interpretation (not an observation): {entry.reasoning}")
        return "\n".join(lines)
    return f"[interaction {entry.t}] verification of goal {entry.goal.index} on {{frame {entry.frame}}}: {entry.feedback.describe()}"


def describe_memory(memory: Memory) -> str:
    if memory.is_empty():
        return "(empty: nothing has been completed and summarised yet)"
    lines = [memory.route_summary or "(no route summary)"]
    if memory.verifications:
        lines.append("Verification outcomes:")
        lines += [f"- {v}" for v in memory.verifications]
    if memory.keyframes:
        lines.append("Keyframes from verification points: " + ", ".join(f"{{frame {f}}}" for f in memory.keyframes))
    return "\n".join(lines)


def _count_actions(actions) -> str:
    parts: list[list] = []
    for a in actions:
        if parts and parts[-1][0] == a.value:
            parts[-1][1] += 1
        else:
            parts.append([a.value, 1])
    return ", ".join(f"{name} x{n}" for name, n in parts)


class MessageBuilder:
    """Accumulates user-message parts; `{frame N}` placeholders become labels (and images if attached)."""

    def __init__(self, frames: FrameArchive, attached: list[int]):
        self.frames = frames
        self.attached = set(attached)
        self.placed: set[int] = set()
        self.parts: list[dict[str, Any]] = []
        self._text: list[str] = []

    def add(self, text: str) -> "MessageBuilder":
        chunks = text.split("{frame ")
        self._text.append(chunks[0])
        for chunk in chunks[1:]:
            number, _, rest = chunk.partition("}")
            index = int(number)
            if index in self.attached and index not in self.placed:
                self._text.append(f"frame {index} (attached):")
                self._flush()
                self.parts.append({"type": "image_url", "image_url": {"url": self.frames.data_url(index)}})
                self.placed.add(index)
            else:
                self._text.append(f"frame {index} ({'attached above' if index in self.placed else 'not attached'})")
            self._text.append(rest)
        self._text.append("\n")
        return self

    def _flush(self) -> None:
        text = "".join(self._text)
        if text.strip():
            self.parts.append({"type": "text", "text": text})
        self._text = []

    def build(self) -> list[dict[str, Any]]:
        self._flush()
        return self.parts


def render_context(
    builder: MessageBuilder,
    memory: Memory,
    recent: list[HistoryEntry],
    goal: Goal | None,
    feedback: Feedback | None,
    current_frame: int | None,
) -> MessageBuilder:
    """The shared layout: memory, recent history, active goal, latest feedback, current view."""
    builder.add("## Memory\n" + describe_memory(memory))
    builder.add("## Recent history since the last memory update")
    builder.add("\n".join(describe_entry(e) for e in recent) if recent else "(none)")
    if goal is not None:
        final = " (final goal: its completion is the instructed stopping condition)" if goal.is_final else ""
        builder.add(f"## Active goal {goal.index}{final}\ngoal: {goal.text}\nverification question: {goal.question}")
    if feedback is not None:
        builder.add("## Latest verification feedback for the active goal\n" + feedback.describe())
    if current_frame is not None:
        builder.add(f"## Current view\n{{frame {current_frame}}}")
    return builder


def text_chars(parts: list[dict[str, Any]]) -> int:
    return sum(len(p["text"]) for p in parts if p.get("type") == "text")


def count_images(messages: list[dict[str, Any]]) -> int:
    return sum(
        1
        for m in messages
        if isinstance(m.get("content"), list)
        for p in m["content"]
        if p.get("type") == "image_url"
    )


def count_text_chars(messages: list[dict[str, Any]]) -> int:
    total = 0
    for m in messages:
        content = m.get("content")
        if isinstance(content, str):
            total += len(content)
        elif isinstance(content, list):
            total += text_chars(content)
    return total
