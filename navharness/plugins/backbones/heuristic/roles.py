"""One reply per role, as the role's prompt asks for it (a JSON object)."""

from __future__ import annotations

import re
from typing import Any

from navharness.plugins.backbones.heuristic.goals import MAX_DETOURS, goal_text, read_goal, read_progress, step_of
from navharness.plugins.backbones.heuristic.instructions import Route, Step, parse
from navharness.plugins.backbones.heuristic.moves import Context, describe
from navharness.plugins.backbones.heuristic.requests import Event, Request, parse_executed
from navharness.plugins.backbones.heuristic.steps import act, agent_step, near_colour
from navharness.plugins.backbones.heuristic.verdicts import judge
from navharness.plugins.backbones.heuristic.vision import COLOURS, WHITE, Camera, View, decode


def current_view(req: Request, camera: Camera) -> View | None:
    url = req.current_image
    img = decode(url) if url else None
    return View(img, camera) if img is not None else None


def context(req: Request, route: Route, view: View | None) -> Context:
    goal = req.active_goal
    ref = read_goal(goal[1]) if goal else None
    step, final = step_of(route, ref)
    if goal and goal[3]:
        final = True
    events = req.goal_events(goal[0]) if goal else []
    return Context(route, step, final, view, events, req.turn_degrees, req.forward_metres, req.max_batch)


# -- Goal Agent ----------------------------------------------------------------------------

def goal_reply(req: Request, route: Route, view: View | None) -> dict[str, Any]:
    p = read_progress(req)
    n = len(route.steps)
    detour: Step | None = None
    if p.last is None:
        index, why = 1, "the episode starts here"
    elif p.last_status == "needs revision":
        index = p.last.index
        if p.detours.get(index, 0) >= MAX_DETOURS and index < n:
            index, why = index + 1, f"step {p.last.index} could not be done after {MAX_DETOURS} detours: skipping it"
        else:
            detour = _detour(view, route.steps[index - 1], route)
            why = f"step {index} needs revision: {'looking from the hallway' if detour.kind == 'room' else 'exploring'} first"
    elif p.last_status == "complete":
        index = p.last.index if p.last.detour else p.last.index + 1
        why = f"{p.last.label} is done"
    else:  # judged but not finished: carry on with it
        index, why = p.last.index, f"{p.last.label} is still under way"
    done = sorted(i for i in p.completed if i < index)
    index = max(1, min(index, n))
    text, question = goal_text(route, index, detour)
    progress = f"{why}; steps done: {', '.join(map(str, done)) or 'none'} of {n}"
    return {"progress": progress, "goal": text, "question": question, "is_final": detour is None and index == n}


def _detour(view: View | None, step: Step, route: Route) -> Step:
    """A corrective goal: from another room, look from the hallway; in the hallway or in the
    room the step is about, explore."""
    if view is None:
        return Step("explore")
    here = near_colour(view)
    room = route.colour_of(step.room) if step.room else ""
    in_place = room in COLOURS and here == COLOURS.index(room)
    if here != WHITE and not in_place and step.room != "hallway":
        return Step("room", room="hallway")
    return Step("explore")


# -- Visuomotor Agent ----------------------------------------------------------------------

def visuomotor_reply(req: Request, route: Route, view: View | None) -> dict[str, Any]:
    ctx = context(req, route, view)
    plan = act(ctx)
    actions = [{"action": a, "count": n} for a, n in plan.actions]
    if req.self_report == "claim" and plan.stops:
        actions.append({"action": "STOP", "count": 1})
    reply: dict[str, Any] = {"observation": plan.observation, "reasoning": plan.note, "actions": actions}
    if req.self_report == "self_check":
        reply["assessment"] = {"completed": plan.completes, "needs_revision": plan.stuck and not plan.completes,
                               "stop": plan.stops, "answer": "yes" if plan.completes else "not yet"}
    elif req.self_report == "claim":
        reply["goal_reached"] = plan.completes
    return reply


# -- Verify Agent --------------------------------------------------------------------------

def verify_reply(req: Request, route: Route, view: View | None) -> dict[str, Any]:
    j = judge(context(req, route, view))
    return {"answer": j.answer, "evidence": j.evidence, "completed": j.completed,
            "needs_revision": j.needs_revision, "stop": j.stop, "next_step": j.next_step}


# -- Memory Agent --------------------------------------------------------------------------

def memory_reply(req: Request, route: Route, view: View | None) -> dict[str, Any]:
    memory = req.sections.get("Memory", "")
    done = re.findall(r"((?:step|detour for step) \d+ of \d+ done: [^;\n]*)", memory, re.IGNORECASE)
    goal = req.active_goal
    ref = read_goal(goal[1]) if goal else None
    events = req.goal_events(goal[0]) if goal else []
    walked = sum(e.advanced for e in events) * req.forward_metres
    turned = sum(e.turned for e in events) * req.turn_degrees
    what = re.split(r" \(|;", goal[1].split(":", 1)[-1])[0].strip().rstrip(".") if goal else "a goal"
    if ref is not None:
        entry = f"{ref.label.lower()} done: {what}"
        if entry.lower() not in (d.lower() for d in done):
            done.append(entry)
    feedback = req.sections.get("Latest verification feedback for the active goal", "")
    outcomes = re.findall(r"^- (.*)$", memory, re.MULTILINE)
    if feedback:
        outcomes.append(f"{ref.label if ref else 'goal'}: {feedback[:200]}")
    latest = f"{ref.label if ref else 'goal'}: {what}; {len(events)} interactions, walked {walked:.1f} m, turned {turned:+g} degrees"
    return {"route_summary": "Route so far: " + "; ".join(done) + "." if done else "Route so far: nothing completed.",
            "latest_goal": latest, "verification_outcomes": outcomes[-12:]}


# -- single agent (harness=single_agent) and its compaction ---------------------------------

_CALL_RESULT = re.compile(r"^(move_forward|turn_left|turn_right|stop)\((\d*)\): (.*)$", re.MULTILINE)


def single_agent_events(req: Request) -> list[Event]:
    """The tool results of the conversation as execution records (the agent's notes are not
    kept there, so each record only says what ran)."""
    events = []
    for i, chunk in enumerate(req.text.split("Results:\n")[1:]):
        runs, blocked = [], 0
        for m in _CALL_RESULT.finditer(chunk.split("View after your actions")[0]):
            r, b = parse_executed(m.group(3))
            runs += r
            blocked += b
        events.append(Event(i, 0, "", runs, blocked))
    return events


def agent_reply(req: Request, route: Route, view: View | None) -> dict[str, Any]:
    """One agent that plans, moves and stops: it works on the first step its view does not
    show as done, reading only the current view and the record of what ran."""
    events = single_agent_events(req)
    step, final = agent_step(route, view)
    ctx = Context(route, step, final, view, events, req.turn_degrees, req.forward_metres, req.max_batch)
    plan = act(ctx)
    calls = [{"tool": {"FORWARD": "move_forward", "LEFT": "turn_left", "RIGHT": "turn_right"}[a], "n": n}
             for a, n in plan.actions if a != "STOP"]
    if plan.stops or any(a == "STOP" for a, _ in plan.actions):
        calls.append({"tool": "stop"})
    return {"reasoning": f"{describe(view)}; working on: {step.kind} {step.room or step.landmark}; {plan.note}",
            "calls": calls or [{"tool": "turn_left", "n": 1}]}


def compaction_reply(req: Request, route: Route, view: View | None) -> dict[str, Any]:
    earlier = re.search(r"Earlier summary:\n(.*?)\n\nSteps to summarise:", req.text, re.DOTALL)
    steps = req.text.split("Steps to summarise:\n", 1)[-1]
    runs, blocked = [], 0
    for line in steps.splitlines():
        r, b = parse_executed(line)
        runs += r
        blocked += b
    total = {a: sum(n for x, n in runs if x == a) for a in ("FORWARD", "LEFT", "RIGHT")}
    prior = earlier.group(1).strip() if earlier and earlier.group(1).strip() != "(none)" else ""
    now = (f"Executed FORWARD x{total['FORWARD']}, LEFT x{total['LEFT']}, RIGHT x{total['RIGHT']}"
           f" ({blocked} forward steps blocked) in the summarised turns (observed, not guessed).")
    return {"summary": (prior + " " + now).strip()[-3500:]}


HANDLERS = {"goal": goal_reply, "visuomotor": visuomotor_reply, "verify": verify_reply, "memory": memory_reply,
            "agent": agent_reply, "compaction": compaction_reply}


def reply(req: Request, camera: Camera) -> dict[str, Any]:
    route = parse(req.instruction)
    needs_view = req.role in ("goal", "visuomotor", "verify", "agent")
    view = current_view(req, camera) if needs_view else None
    handler = HANDLERS.get(req.role)
    if handler is None:
        return {"answer": "This backbone only answers the navigation agents' requests."}
    return handler(req, route, view)
