"""Goal texts: how the heuristic names its sub-goals, and how it reads them back.

A goal text starts with "Step i of n" (the i-th step of the parsed instruction) or "Detour
for step i of n" (a corrective goal after a revision). Everything the Goal Agent needs to know
about progress is read from those texts where they come back: in the execution records and
verdicts of the recent history, and in the memory the Memory Agent wrote.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from navharness.plugins.backbones.heuristic.instructions import Route, Step
from navharness.plugins.backbones.heuristic.requests import Request

_HEAD = re.compile(r"(Step|Detour for step) (\d+) of (\d+)", re.IGNORECASE)
MAX_DETOURS = 2  # corrective goals per step before the step is skipped


@dataclass(frozen=True)
class GoalRef:
    index: int  # 1-based step number
    total: int
    detour: bool
    text: str

    @property
    def label(self) -> str:
        return f"{'Detour for step' if self.detour else 'Step'} {self.index} of {self.total}"


def read_goal(text: str) -> GoalRef | None:
    m = _HEAD.search(text or "")
    if not m:
        return None
    return GoalRef(int(m.group(2)), int(m.group(3)), m.group(1).lower().startswith("detour"), text)


def step_of(route: Route, ref: GoalRef | None) -> tuple[Step, bool]:
    """The step a goal text stands for, and whether it is the final one."""
    steps = route.steps
    if ref is None or not 1 <= ref.index <= len(steps):
        return steps[-1], True  # an unknown goal: treat it as the way to the endpoint
    if ref.detour:
        m = re.search(r"go into the ([a-z ]+?) \(", ref.text)
        if m:
            return Step("room", room=m.group(1), text=ref.text), False
        return Step("explore", text=ref.text), False
    return steps[ref.index - 1], ref.index == len(steps)


def colour_words(route: Route, room: str) -> str:
    word = route.colour_of(room)
    return f"{word} walls" if word else "walls of unknown colour"


def goal_text(route: Route, index: int, detour: Step | None = None) -> tuple[str, str]:
    """(goal, verification question) for step `index` (1-based), or a detour for it."""
    n = len(route.steps)
    if detour is not None:
        if detour.kind == "room":
            text = f"Detour for step {index} of {n}: go into the {detour.room} ({colour_words(route, detour.room)}) to look for the way on."
            return text, f"Is the robot inside the {detour.room}, past its doorway?"
        return (f"Detour for step {index} of {n}: explore: walk to open floor and look around again.",
                "Has the robot moved to a new spot from which to look again?")
    step = route.steps[index - 1]
    head = f"Step {index} of {n}:"
    hint = f" (after: {'; '.join(step.hints)})" if step.hints else ""
    if step.kind == "orient":
        side = "left" if step.angle > 0 else "right"
        what = "turn around on the spot" if abs(step.angle) >= 180 else f"turn {abs(step.angle)} degrees to the {side} on the spot"
        return f"{head} {what}.", f"Has the robot turned about {abs(step.angle)} degrees to the {side}?"
    if step.kind == "turn":
        side = "left" if step.angle > 0 else "right"
        where = f" after about {step.metres:g} m" if step.metres else ""
        return (f"{head} turn {abs(step.angle)} degrees to the {side}{where}{hint}.",
                f"Has the robot turned about {abs(step.angle)} degrees to the {side}?")
    if step.kind == "room":
        how = f", turning {step.side} at the doorway" if step.side else ""
        frm = f" from the {step.came_from}" if step.came_from else ""
        far = f" about {step.metres:g} m on" if step.metres else ""
        return (f"{head} go{frm} through the doorway{far} into the {step.room} ({colour_words(route, step.room)}){how}{hint}.",
                f"Is the robot inside the {step.room}: {colour_words(route, step.room)} around it and the doorway behind it?")
    if step.kind == "approach":
        return (f"{head} walk up to the {step.landmark}{hint}.",
                f"Is the {step.landmark} right in front of the robot, within about 1.5 m?")
    if step.kind == "stop_landmark":
        room = f" in the {step.room}" if step.room else ""
        return (f"{head} stop next to the {step.landmark}{room}{hint}.",
                f"Is the robot next to the {step.landmark}, within about 1 m of it?")
    if step.kind == "stop_walk":
        far = f"after about {step.metres:g} m" if step.metres else "at the end of the route"
        return f"{head} stop {far}{hint}.", f"Has the robot walked about {step.metres:g} m?"
    return (f"{head} stop in the middle of the {step.room} ({colour_words(route, step.room)}){hint}.",
            f"Is the robot in the middle of the {step.room}, about equally far from its walls?")


@dataclass
class Progress:
    completed: set[int]  # step numbers done
    last: GoalRef | None  # the goal judged most recently
    last_status: str  # its verdict: complete | needs revision | not yet complete | ""
    detours: dict[int, int]  # step number -> detours proposed so far


def read_progress(req: Request) -> Progress:
    """What the visible history and memory say about the route so far."""
    memory = req.sections.get("Memory", "")
    completed: set[int] = set()
    detours: dict[int, int] = {}
    for m in re.finditer(r"(step|detour for step) (\d+) of \d+ done", memory, re.IGNORECASE):
        if m.group(1).lower() == "step":
            completed.add(int(m.group(2)))
    for m in re.finditer(r"goal \d+ completed: (Step|Detour for step) (\d+) of", memory):  # mechanical memory
        if m.group(1) == "Step":
            completed.add(int(m.group(2)))
    seen_detours: set[tuple[int, int]] = set()
    for m in re.finditer(r"Detour for step (\d+) of \d+", memory):
        seen_detours.add((int(m.group(1)), -1 - len(seen_detours)))
    texts = {e.goal: e.goal_text for e in req.events}
    for goal, text in texts.items():
        ref = read_goal(text)
        if ref and ref.detour:
            seen_detours.add((ref.index, goal))
    for step, _ in seen_detours:
        detours[step] = detours.get(step, 0) + 1
    last, status = None, ""
    for v in req.verdicts:
        ref = read_goal(texts.get(v.goal, ""))
        if ref and v.status == "complete" and not ref.detour:
            completed.add(ref.index)
        last, status = ref, v.status
    if last is None:
        m = re.search(r"Latest completed goal: (.*)", memory)
        if m:
            last, status = read_goal(m.group(1)), "complete"
        elif (refs := [read_goal(t) for t in re.findall(r"goal \d+ completed: ([^\n]*)", memory)]) and refs[-1]:
            last, status = refs[-1], "complete"
    return Progress(completed, last, status, detours)
