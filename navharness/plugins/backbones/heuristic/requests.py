"""Reading a chat request the way a VLM would: its role, the instruction, the history text
and the attached images. Nothing else is looked at, so the heuristic works on any request
built in this format, by navharness or by hand.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

ROLE_MARKERS = (
    ("goal", "Your role: the Goal Agent"),
    ("verify", "Your role: the Verify Agent"),
    ("visuomotor", "Your role: the Visuomotor Agent"),
    ("memory", "Your role: the Memory Agent"),
    ("agent", "Your role: a single navigation agent"),
    ("compaction", "Your role: the context compactor"),
)
ACTIONS = ("FORWARD", "LEFT", "RIGHT", "STOP")


@dataclass
class Event:
    """One execution record of the history: what ran under which goal, and the agent's note."""

    t: int
    goal: int
    goal_text: str
    executed: list[tuple[str, int]]  # run-length, in order: [("FORWARD", 3), ("LEFT", 2)]
    blocked: int = 0  # forward steps that hit something
    note: str = ""  # the Visuomotor Agent's reasoning (its own earlier words)

    def count(self, action: str) -> int:
        return sum(n for a, n in self.executed if a == action)

    @property
    def turned(self) -> int:
        """Turn steps, positive to the left."""
        return self.count("LEFT") - self.count("RIGHT")

    @property
    def advanced(self) -> int:
        """Forward steps that moved."""
        return max(0, self.count("FORWARD") - self.blocked)


@dataclass
class Verdict:
    t: int
    goal: int
    status: str  # "complete" | "needs revision" | "not yet complete"
    stop: bool
    text: str


@dataclass
class Request:
    role: str
    system: str
    text: str  # every text part of the user/assistant/tool messages, images as "<image N>"
    images: list[str]  # data URLs, in order of appearance
    instruction: str = ""
    turn_degrees: float = 15.0
    forward_metres: float = 0.25
    max_batch: int = 20
    self_report: str = ""  # "" | "self_check" | "claim"
    sections: dict[str, str] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    verdicts: list[Verdict] = field(default_factory=list)
    messages: list[dict[str, Any]] = field(default_factory=list)

    @property
    def current_image(self) -> str | None:
        """The view to act on: the one under "## Current view", else the last image."""
        m = re.search(r"## Current view\s*\nframe \d+ \(attached\):<image (\d+)>", self.text)
        if m:
            return self.images[int(m.group(1))]
        return self.images[-1] if self.images else None

    @property
    def active_goal(self) -> tuple[int, str, str, bool] | None:
        """(index, goal text, question, is_final) of the "## Active goal" section."""
        m = re.search(r"## Active goal (\d+)( \(final goal[^\n]*)?\ngoal: (.*)\nverification question: (.*)", self.text)
        if not m:
            return None
        return int(m.group(1)), m.group(3).strip(), m.group(4).strip(), bool(m.group(2))

    def goal_events(self, index: int) -> list[Event]:
        return [e for e in self.events if e.goal == index]


def role_of(system: str) -> str:
    for role, marker in ROLE_MARKERS:
        if marker in system:
            return role
    return "other"


def read_request(messages: list[dict[str, Any]]) -> Request:
    system_parts, text_parts, images = [], [], []
    for m in messages:
        content = m.get("content")
        parts = [{"type": "text", "text": content}] if isinstance(content, str) else (content or [])
        for p in parts:
            if not isinstance(p, dict):
                continue
            if p.get("type") == "text":
                (system_parts if m.get("role") == "system" else text_parts).append(str(p.get("text", "")))
            elif p.get("type") == "image_url":
                url = p.get("image_url", {})
                url = url.get("url", "") if isinstance(url, dict) else str(url)
                text_parts.append(f"<image {len(images)}>")
                images.append(url)
        if m.get("role") == "assistant" and m.get("tool_calls"):
            text_parts.append(str(m["tool_calls"]))
    system = "\n".join(system_parts)
    text = "".join(p if p.startswith("<image ") else p + ("" if p.endswith("\n") else "\n") for p in text_parts)
    req = Request(role_of(system), system, text, images, messages=messages)
    req.instruction = _instruction(system, text)
    req.turn_degrees = _number(r"turns in place by ([\d.]+) degrees", system, 15.0)
    req.forward_metres = _number(r"FORWARD moves ([\d.]+) m", system, 0.25)
    req.max_batch = int(_number(r"at most (\d+) primitives", system, 20))
    if "judge the active goal yourself" in system:
        req.self_report = "self_check"
    elif "There is no verifier" in system:
        req.self_report = "claim"
    req.sections = _sections(text)
    req.events, req.verdicts = _history(req.sections.get("Recent history since the last memory update", ""))
    return req


def _instruction(system: str, text: str) -> str:
    m = re.search(r"Navigation instruction:\s*\n(.*?)\n\s*\n", system, re.DOTALL)
    if m:
        return m.group(1).strip()
    m = re.search(r"Instruction: (.*?)(?:\n\s*\n|$)", text, re.DOTALL)  # the compaction request
    return m.group(1).strip() if m else ""


def _number(pattern: str, text: str, default: float) -> float:
    m = re.search(pattern, text)
    return float(m.group(1)) if m else default


def _sections(text: str) -> dict[str, str]:
    out = {}
    for m in re.finditer(r"^## ([^\n]+)\n(.*?)(?=^## |\Z)", text, re.DOTALL | re.MULTILINE):
        title = re.sub(r"^Active goal \d+.*", "Active goal", m.group(1).strip())
        out[title] = m.group(2).strip()
    return out


_EVENT = re.compile(r"^\[interaction (\d+)\] goal (\d+): (.*)$")
_VERDICT = re.compile(r"^\[interaction (\d+)\] verification of goal (\d+) on frame \d+.*?: \[([^\]]*)\] ?(.*)$")
_EXECUTED = re.compile(r"executed ((?:(?:FORWARD|LEFT|RIGHT|STOP) x\d+(?:, )?)+|nothing)")
_BLOCKED = re.compile(r"blocked by an obstacle on (\d+) forward step")


def parse_executed(text: str) -> tuple[list[tuple[str, int]], int]:
    m = _EXECUTED.search(text)
    runs = []
    if m and m.group(1) != "nothing":
        for name, n in re.findall(r"(FORWARD|LEFT|RIGHT|STOP) x(\d+)", m.group(1)):
            runs.append((name, int(n)))
    b = _BLOCKED.search(text)
    return runs, int(b.group(1)) if b else 0


def _history(text: str) -> tuple[list[Event], list[Verdict]]:
    events, verdicts = [], []
    current: Event | None = None
    for line in text.splitlines():
        if m := _VERDICT.match(line):
            status = m.group(3)
            verdicts.append(Verdict(int(m.group(1)), int(m.group(2)), status.split(";")[0].strip(),
                                    "stopping condition verified" in status, m.group(4)))
            current = None
        elif m := _EVENT.match(line):
            current = Event(int(m.group(1)), int(m.group(2)), m.group(3).strip(), [])
            events.append(current)
        elif current is not None and "requested" in line and "executed" in line:
            current.executed, current.blocked = parse_executed(line)
        elif current is not None and line.strip().startswith("Visuomotor Agent's interpretation"):
            current.note = line.split(":", 1)[1].strip()
    return events, verdicts
