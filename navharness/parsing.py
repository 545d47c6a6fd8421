"""Robust parsing of the agents' JSON replies.

Models wrap JSON in prose or code fences, add trailing commas, or return something else
entirely. `parse_json_object` finds the first JSON object in a reply; the per-role readers
check its fields and raise `ReplyError` with a message that is sent back to the model
on a retry.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

from navharness.types import Action

MAX_REPLY_CHARS = 20_000  # longer replies are cut before parsing (hostile or runaway output)


class ReplyError(ValueError):
    """The reply cannot be used; the message tells the model what to fix."""


_FENCE = re.compile(r"```(?:json)?\s*(.*?)```", re.DOTALL)
_TRAILING_COMMA = re.compile(r",\s*([}\]])")


def parse_json_object(text: str) -> dict[str, Any]:
    text = (text or "")[:MAX_REPLY_CHARS]
    candidates = [m.group(1) for m in _FENCE.finditer(text)] + [text]
    for candidate in candidates:
        start = candidate.find("{")
        while start != -1:
            obj = _balanced_object(candidate, start)
            if obj is not None:
                for attempt in (obj, _TRAILING_COMMA.sub(r"\1", obj)):
                    try:
                        value = json.loads(attempt)
                    except json.JSONDecodeError:
                        continue
                    if isinstance(value, dict):
                        return value
            start = candidate.find("{", start + 1)
    raise ReplyError("the reply contains no JSON object")


def _balanced_object(text: str, start: int) -> str | None:
    depth, in_string, escaped = 0, False, False
    for i in range(start, len(text)):
        ch = text[i]
        if in_string:
            escaped = not escaped and ch == "\\"
            if ch == '"' and not escaped:
                in_string = False
            if ch != "\\":
                escaped = False
            continue
        if ch == '"':
            in_string = True
        elif ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                return text[start : i + 1]
    return None


def as_bool(value: Any, key: str) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().lower() in ("true", "yes", "false", "no"):
        return value.strip().lower() in ("true", "yes")
    if value is None:
        return False
    raise ReplyError(f'"{key}" must be true or false')


def as_text(value: Any, key: str, required: bool = False, limit: int = 2000) -> str:
    if value is None or value == "":
        if required:
            raise ReplyError(f'"{key}" is missing or empty')
        return ""
    if not isinstance(value, (str, int, float)):
        raise ReplyError(f'"{key}" must be a string')
    return str(value)[:limit]


_ALIASES = {
    "FORWARD": Action.FORWARD, "MOVE_FORWARD": Action.FORWARD, "F": Action.FORWARD,
    "LEFT": Action.LEFT, "TURN_LEFT": Action.LEFT, "L": Action.LEFT,
    "RIGHT": Action.RIGHT, "TURN_RIGHT": Action.RIGHT, "R": Action.RIGHT,
    "STOP": Action.STOP,
}


@dataclass
class ActionBatch:
    actions: list[Action]
    capped: bool = False  # the reply asked for more than max_batch primitives


def parse_actions(value: Any, max_batch: int) -> ActionBatch:
    """Read `actions` as [{"action": A, "count": n}] or ["FORWARD", ...] or "FORWARD x3, LEFT".

    Unknown names and non-positive counts are rejected (never executed); anything after a
    STOP is dropped; the batch is capped at max_batch primitives.
    """
    if isinstance(value, str):
        value = [part.strip() for part in re.split(r"[,;\n]", value) if part.strip()]
    if not isinstance(value, list) or not value:
        raise ReplyError('"actions" must be a non-empty list of {"action": ..., "count": ...}')
    out: list[Action] = []
    capped = False
    for item in value:
        name, count = _action_item(item)
        action = _ALIASES.get(name.strip().upper().replace(" ", "_"))
        if action is None:
            raise ReplyError(f'unknown action {name[:40]!r}; allowed: FORWARD, LEFT, RIGHT, STOP')
        if action is Action.STOP:  # costs no movement: kept even when the batch is full
            out.append(action)
            break
        room = max_batch - len(out)
        if count > room:
            capped = True
        out += [action] * min(count, room)
    return ActionBatch(out, capped)


def _action_item(item: Any) -> tuple[str, int]:
    if isinstance(item, dict):
        name, count = item.get("action", item.get("name", "")), item.get("count", 1)
    elif isinstance(item, str):
        m = re.fullmatch(r"\s*([A-Za-z_ ]+?)\s*(?:[x\*]\s*(\d+)|\((\d+)\))?\s*", item)
        if not m:
            raise ReplyError(f"cannot read action {item[:40]!r}")
        name, count = m.group(1), int(m.group(2) or m.group(3) or 1)
    else:
        raise ReplyError("each action must be an object or a string")
    if not isinstance(name, str):
        raise ReplyError("an action name must be a string")
    if isinstance(count, bool) or not isinstance(count, (int, float)) or int(count) != count:
        raise ReplyError(f"the count of {name[:40]!r} must be a positive integer")
    if count < 1:
        raise ReplyError(f"the count of {name[:40]!r} must be at least 1")
    return name, int(min(count, 10**6))
