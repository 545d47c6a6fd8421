"""The Verify Agent's judgment: is the active step done, from the latest view and the
record of what was executed (the notes say what the movements were meant to achieve; the
view has to agree)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from navharness.plugins.backbones.heuristic.moves import FULL_SCAN, Context, turned_as_told
from navharness.plugins.backbones.heuristic.requests import Event
from navharness.plugins.backbones.heuristic.steps import PASS_DISTANCE, STOP_DISTANCE, below_view, room_centre


@dataclass
class Judgment:
    completed: bool
    needs_revision: bool
    stop: bool
    answer: str
    evidence: str
    next_step: str


def judge(ctx: Context) -> Judgment:
    step, view = ctx.step, ctx.view
    last = ctx.events[-1] if ctx.events else None
    if view is None:
        return Judgment(False, False, False, "no image to judge from", "", "look around")
    if step.kind in ("orient", "turn"):
        turned = turned_as_told(ctx)
        done = abs(turned - step.angle) <= ctx.turn_degrees * 0.5 + 1e-6 or (step.angle and turned / step.angle >= 0.85)
        return _verdict(ctx, bool(done), f"turned {turned:+g} of {step.angle:+g} degrees (left positive)")
    if step.kind == "room":
        return _judge_room(ctx, last)
    if step.kind in ("approach", "stop_landmark"):
        return _judge_landmark(ctx, last)
    if step.kind == "stop_centre":
        colour = ctx.colour(step.room)
        inside = colour >= 0 and view.fraction(colour) >= 0.4
        centre = room_centre(view, colour) if inside else None
        near = centre is not None and math.hypot(*centre) <= 1.2
        claimed = last is not None and last.note.startswith("[centre]") and inside
        return _verdict(ctx, near or claimed, f"{step.room} walls {int(100 * view.fraction(colour))}% of the view"
                        + (f"; its middle about {math.hypot(*centre):.1f} m away" if centre else ""))
    if step.kind == "stop_walk":
        return _verdict(ctx, ctx.walked() >= step.metres - 0.3, f"walked {ctx.walked():g} of {step.metres:g} m")
    if step.kind == "explore":
        return _verdict(ctx, ctx.walked() >= 1.5 or (last is not None and last.blocked > 0), f"walked {ctx.walked():.1f} m")
    return _verdict(ctx, False, "unknown step")


def _verdict(ctx: Context, done: bool, evidence: str, stuck: bool = False) -> Judgment:
    last = ctx.events[-1].note if ctx.events else ""
    stuck = stuck or last.startswith("[explore] going round in circles")
    if stuck and not done:
        return Judgment(False, True, False, "no: the target cannot be found from here", evidence,
                        "revise the goal: look elsewhere")
    if done:
        stop = ctx.final
        return Judgment(True, False, stop, "yes", evidence, "stop here" if stop else "go on with the next part of the route")
    return Judgment(False, False, False, "not yet", evidence, "keep going")


def _judge_room(ctx: Context, last: Event | None) -> Judgment:
    view, step = ctx.view, ctx.step
    colour = ctx.colour(step.room)
    if colour < 0:
        return _verdict(ctx, ctx.walked() >= 3.0, f"walked {ctx.walked():.1f} m toward the {step.room or 'next room'}")
    frac = view.fraction(colour)
    went_through = last is not None and last.note.startswith("[through") and last.advanced >= 2
    inside = frac >= 0.85 or (went_through and frac >= 0.3)
    evidence = f"{step.room} walls cover {int(100 * frac)}% of the view" + (", after walking through the doorway" if went_through else "")
    return _verdict(ctx, inside, evidence, stuck=ctx.scanned() >= FULL_SCAN)


def _judge_landmark(ctx: Context, last: Event | None) -> Judgment:
    view, step = ctx.view, ctx.step
    target = STOP_DISTANCE if step.kind == "stop_landmark" else PASS_DISTANCE
    blob = view.find(step.landmark)
    if blob is not None:
        bumped = last is not None and last.blocked and blob.distance <= 2.0
        claimed = last is not None and last.note.startswith("[reached]") and blob.distance <= 2.2
        close = bumped or claimed or (blob.distance <= target + 0.4 and abs(blob.bearing) <= 40)
        return _verdict(ctx, close, f"the {step.landmark} is in view at {blob.bearing:+.0f} deg, about {blob.distance:.1f} m")
    expected = re.search(r"then about ([\d.]+) m", last.note) if last is not None and last.blocked else None
    if expected and last.note.startswith("[landmark") and float(expected.group(1)) <= 2.0:
        return _verdict(ctx, True, f"the robot bumped into something walking up to the {step.landmark}, out of view below")
    before = below_view(ctx, last)
    if before is not None:
        return _verdict(ctx, True, f"the {step.landmark} was {before:.1f} m ahead after the last movements and is now below the view")
    if last is not None and last.note.startswith("[reached]"):
        return _verdict(ctx, True, "the robot reported standing next to it")
    return _verdict(ctx, False, f"the {step.landmark} is not in view", stuck=ctx.scanned() >= FULL_SCAN)
