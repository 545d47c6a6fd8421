"""The Visuomotor Agent's decision for each kind of step: turn, go through a doorway into a
room, walk up to a landmark, stop in the middle of a room, walk a distance, explore.
"""

from __future__ import annotations

import math
import re

from navharness.plugins.backbones.heuristic.appearance import LANDMARK_LOOKS
from navharness.plugins.backbones.heuristic.doorways import Opening, openings
from navharness.plugins.backbones.heuristic.instructions import Route, Step
from navharness.plugins.backbones.heuristic.moves import (
    CLEARANCE, Context, Plan, describe, explore_moves, go_toward, in_corridor, open_bearing, quantised, recall,
    remember_objects, repeats, scan, sidestep, turn_to, turned_as_told, walk_on,
)
from navharness.plugins.backbones.heuristic.requests import Event
from navharness.plugins.backbones.heuristic.vision import COLOURS, WHITE, View

STOP_DISTANCE = 0.7  # metres to a landmark's near surface when stopping next to it
PASS_DISTANCE = 1.4  # ... when only walking up to it (turn at it)
PRE_DOOR = 0.9  # metres in front of a doorway to line up before walking through


def act(ctx: Context) -> Plan:
    kind = ctx.step.kind
    if ctx.view is None:
        return Plan([("LEFT", 1)], "[scan] no image to look at: turning to get a view")
    last = ctx.events[-1] if ctx.events else None
    if last is not None:
        ctx.view.remembered = recall(last, ctx.turn_degrees, ctx.forward_metres)
    if last is not None and last.blocked and kind not in ("orient", "turn", "approach", "stop_landmark"):
        plan = sidestep(ctx)
    elif kind in ("orient", "turn"):
        plan = _act_turn(ctx)
    elif kind == "room":
        plan = _act_room(ctx)
    elif kind in ("approach", "stop_landmark"):
        plan = _act_landmark(ctx)
    elif kind == "stop_centre":
        plan = _act_centre(ctx)
    elif kind == "stop_walk":
        plan = _act_stop_walk(ctx)
    else:  # explore
        plan = _act_explore(ctx)
    if repeats(ctx, plan.note) >= 2 and not plan.completes:
        plan = Plan(explore_moves(ctx), "[explore] going round in circles: moving to open floor to look afresh", stuck=True)
    plan.observation = plan.observation or describe(ctx.view)
    plan.note += remember_objects(ctx.view)  # for the next call, which may not see them
    if not plan.actions:  # a reply must move: glance aside and back
        plan.actions = [("LEFT", 1), ("RIGHT", 1)]
    return plan


def _act_turn(ctx: Context) -> Plan:
    step = ctx.step
    if step.kind == "turn" and step.metres and not turned_as_told(ctx) and ctx.walked() < step.metres - 0.5:
        return walk_on(ctx, step.metres - ctx.walked(), f"[walk] {ctx.walked():.1f} of {step.metres:g} m before turning")
    left = step.angle - turned_as_told(ctx)
    side = "left" if left > 0 else "right"
    return Plan(ctx.turns(left), f"[turn] turning {abs(left):g} degrees {side} as instructed", completes=True)


def _act_stop_walk(ctx: Context) -> Plan:
    """Walk what the instruction said, then stop."""
    left = ctx.step.metres - ctx.walked()
    if left >= ctx.forward_metres:
        plan = walk_on(ctx, left, f"[walk] {ctx.walked():g} of {ctx.step.metres:g} m before stopping")
        walked = sum(n for a, n in plan.actions if a == "FORWARD") * ctx.forward_metres
        plan.completes = plan.stops = ctx.final and ctx.walked() + walked >= ctx.step.metres - 0.3
        return plan
    return Plan([], f"[reached] walked {ctx.walked():g} m as instructed", completes=True, stops=ctx.final)


def _act_explore(ctx: Context) -> Plan:
    return Plan(explore_moves(ctx), "[explore] walking to open floor to look again", completes=True)


def _act_room(ctx: Context) -> Plan:
    step, view = ctx.step, ctx.view
    colour = ctx.colour(step.room)
    if colour < 0:  # a room this backbone does not know the look of: follow the open floor
        plan = walk_on(ctx, 3.0, f"[walk] toward the {step.room or 'next room'}, whose walls I cannot tell")
        plan.completes = ctx.walked() >= 3.0
        return plan
    name = f"the {step.room} ({COLOURS[colour]} walls)"
    here = ctx.colour(step.came_from) if step.came_from else near_colour(view)
    doors = [o for o in openings(view, colour, here if here != colour else -1) if o.right - o.left >= 2]
    if colour >= 0 and view.fraction(colour) >= 0.85 and ctx.last_note.startswith("[through"):
        return Plan([("FORWARD", ctx.steps(1.0))], f"[through] inside {name}: stepping in", completes=True)
    if doors:
        return _approach_door(ctx, max(doors, key=lambda o: o.right - o.left), name)
    if step.metres and ctx.walked() < step.metres - 0.5 and view.free_ahead() > 1.2:
        return walk_on(ctx, step.metres - ctx.walked(), f"[walk] {ctx.walked():.1f} of about {step.metres:g} m toward {name}")
    if step.came_from == "hallway" and in_corridor(view) and ctx.walked() < 14 and view.free_ahead() > 1.5 and not ctx.scanned():
        return walk_on(ctx, 3.0, f"[walk] along the hallway looking for {name}")
    return scan(ctx, name, prefer_left=step.side != "right")


def _enter_first(ctx: Context, room: str) -> Plan:
    """The step happens in `room`, which the agent is not in yet: go through its doorway."""
    sub = Context(ctx.route, Step("room", room=room), False, ctx.view, ctx.events,
                  ctx.turn_degrees, ctx.forward_metres, ctx.max_batch)
    plan = _act_room(sub)
    plan.completes = plan.stops = False
    return plan


def _approach_door(ctx: Context, door: Opening, name: str) -> Plan:
    """Walk through a doorway seen in view: straight through when lined up with it, else to a
    spot in front of it first, turning to face it there (the next view checks the line-up)."""
    view = ctx.view
    centre, normal = door.centre, door.normal
    where = f"doorway to {name} at {door.bearing:+.0f} deg"
    mid = slice(int(view.w * 0.4), int(math.ceil(view.w * 0.6)))
    ahead = float((view.wall[mid] == door.colour).mean()) >= 0.8
    if centre is None or normal is None:
        # Jambs not located: the doorway is close, or cut by the image edge.
        free = view.free_ahead()
        if ahead and free >= 1.0:
            n = ctx.steps(min(free - 0.5, 1.6))
            return Plan([("FORWARD", n)], f"[through] {where}, straight ahead: walking through", completes=True)
        if door.clipped and door.right - door.left < view.w * 0.3:
            toward = door.bearing + (15 if door.left > 0 else -15)
            return Plan(turn_to(ctx, toward), f"[look] {where}, partly out of view: turning to it")
        return go_toward(ctx, door.bearing, 0.75, f"[approach] {where}, near: closing in")
    cx, cz = centre
    nx, nz = normal
    offset = abs(cx * nz - cz * nx)  # distance of the agent from the doorway's axis
    facing = math.degrees(math.atan2(nx, nz))  # the doorway's axis, as a bearing
    plane = cx * nx + cz * nz  # distance to the doorway's plane along its axis
    where += f", {math.hypot(cx, cz):.1f} m"
    if offset <= 0.25 and abs(facing) <= 25 or (plane <= 0.6 and math.hypot(cx, cz) <= 1.5):
        bearing = math.degrees(math.atan2(cx, cz))
        q = quantised(ctx, bearing)
        n = ctx.steps(plane + 0.9)
        return Plan(ctx.batch(turn_to(ctx, q), [("FORWARD", n)]), f"[through] {where}: walking through it", completes=True)
    ax, az = cx - nx * PRE_DOOR, cz - nz * PRE_DOOR  # lined up in front of the doorway
    bearing = math.degrees(math.atan2(ax, az))
    q = quantised(ctx, bearing)
    need = ctx.steps(math.hypot(ax, az))
    n = min(need, ctx.steps(view.free_towards(q) - CLEARANCE), ctx.max_batch - abs(round(q / ctx.turn_degrees)))
    if abs(q) > 40 or n < need:  # cannot get there in one go: head there, look again
        return go_toward(ctx, bearing, math.hypot(ax, az), f"[approach] {where}: heading for the spot in front of it")
    then = quantised(ctx, facing - q)
    return Plan(ctx.batch(turn_to(ctx, q), [("FORWARD", n)], turn_to(ctx, then)),
                f"[approach] {where}: lining up {PRE_DOOR:g} m in front of it")


def below_view(ctx: Context, event: Event | None) -> float | None:
    """If the last movements walked up to the landmark and it should now be too close to be
    seen (under the bottom edge), the distance the note expected; else None."""
    if event is None or not event.note.startswith("[landmark") or not event.advanced or event.blocked:
        return None
    m = re.search(r"then about ([\d.]+) m", event.note)
    look = LANDMARK_LOOKS.get(ctx.step.landmark)
    if not m or look is None:
        return None
    expected = float(m.group(1))
    # Near objects drop out of the view's bottom (or out of the detector's reach: dark ones
    # lose their colour up close); a walk that was to end next to it is trusted this far.
    hidden = (ctx.view.camera.height - look.height) / math.tan(math.radians(ctx.view.vfov / 2))
    return expected if expected <= max(hidden, STOP_DISTANCE) + 0.9 else None


def _act_landmark(ctx: Context) -> Plan:
    step, view = ctx.step, ctx.view
    stop = step.kind == "stop_landmark"
    target = STOP_DISTANCE if stop else PASS_DISTANCE
    blob = view.find(step.landmark)
    if blob is None:
        before = below_view(ctx, ctx.events[-1] if ctx.events else None)
        if before is not None:
            return Plan([], f"[reached] the {step.landmark} is below the view, about {before:.1f} m ahead",
                        completes=True, stops=stop and ctx.final)
        colour = ctx.colour(step.room) if step.room else -1
        outside = colour >= 0 and near_colour(view) != colour and view.fraction(colour) < 0.3
        if outside and openings(view, colour):
            return _enter_first(ctx, step.room)
        if not ctx.scanned() and ctx.walked() < 1.0 and view.free_ahead() >= 2.0:
            # Just in through a doorway, the jambs hide much of the room: walk in, then look.
            return go_toward(ctx, open_bearing(view, 20.0), 1.25, f"[enter] the {step.landmark} not in view: walking further in")
        return scan(ctx, f"the {step.landmark}", prefer_left=_prefers_left(ctx))
    last = ctx.events[-1] if ctx.events else None
    if last is not None and last.blocked:
        if blob.distance <= 2.0:
            return Plan([], f"[reached] bumped into the {step.landmark}: next to it", completes=True, stops=stop and ctx.final)
        if last.advanced == 0:  # stuck on something else on the way
            return sidestep(ctx)
    where = f"the {step.landmark} at {blob.bearing:+.0f} deg, {blob.distance:.1f} m"
    want = blob.distance - target
    if want < ctx.forward_metres and abs(blob.bearing) <= 25:
        return Plan([], f"[reached] {where}: next to it", completes=True, stops=stop and ctx.final)
    plan = go_toward(ctx, blob.bearing, max(want, 0.0), f"[landmark] {where}")
    if plan.hemmed and blob.distance <= 2.0:  # something in the way right before it
        return Plan([], f"[reached] {where}: as close as the floor allows", completes=True, stops=stop and ctx.final)
    walked = sum(n for a, n in plan.actions if a == "FORWARD") * ctx.forward_metres
    after = blob.distance - walked if plan.direct else blob.distance
    plan.completes = plan.direct and after <= target + 0.3
    plan.stops = plan.completes and stop and ctx.final
    plan.note += f", then about {after:.1f} m from it"
    return plan


def _prefers_left(ctx: Context) -> bool:
    for e in reversed(ctx.events):
        if e.turned:
            return e.turned > 0
    return True


def room_centre(view: View, colour: int) -> tuple[float, float] | None:
    """The middle of the visible part of the room with walls of `colour`, in the agent's
    frame, from where its walls meet the floor."""
    cols = [c for c in range(view.w) if view.wall[c] == colour and view.base[c] < view.h]
    if len(cols) < view.w // 8:
        return None
    xs, zs = [], []
    for c in cols:
        z = float(view.depth[c])
        xs.append(z * (c + 0.5 - view.w / 2) / view.f)
        zs.append(z)
    far = sorted(zs)[int(0.8 * (len(zs) - 1))]
    x_lo, x_hi = min(xs), max(xs)
    return ((x_lo + x_hi) / 2, far / 2)


def _act_centre(ctx: Context) -> Plan:
    step, view = ctx.step, ctx.view
    colour = ctx.colour(step.room)
    if colour < 0 or view.fraction(colour) < 0.4:
        return _enter_first(ctx, step.room)
    centre = room_centre(view, colour)
    if centre is None:
        return scan(ctx, f"the middle of the {step.room}")
    x, z = centre
    d = math.hypot(x, z)
    if d <= 0.8:
        return Plan([], f"[centre] in the middle of the {step.room}", completes=True, stops=ctx.final)
    plan = go_toward(ctx, math.degrees(math.atan2(x, z)), d, f"[centre] the middle of the {step.room} is about {d:.1f} m away")
    plan.completes = plan.direct
    plan.stops = plan.direct and ctx.final
    return plan


def near_colour(view: View) -> int:
    """The wall colour of the room the agent is in: the colour of the nearest walls."""
    order = sorted(range(view.w), key=lambda c: view.depth[c])[: max(1, view.w // 3)]
    known = [int(view.wall[c]) for c in order if view.wall[c] >= 0]
    return max(set(known), key=known.count) if known else -1


def agent_step(route: Route, view: View | None) -> tuple[Step, bool]:
    """The step a single agent works on: the stop once its room (or landmark) is in reach,
    else the room after the one it is in along the instruction's rooms."""
    final = route.steps[-1]
    if view is None:
        return final, True
    here = near_colour(view)

    def colour(room: str) -> int:
        word = route.colour_of(room)
        return COLOURS.index(word) if word in COLOURS else -2
    if final.kind == "stop_landmark" and view.find(final.landmark) is not None:
        return final, True
    goal_room = final.room or next((s.room for s in reversed(route.steps) if s.kind == "room"), "")
    if here == colour(goal_room):
        return final, True
    if goal_room and openings(view, colour(goal_room)):
        return Step("room", room=goal_room), False
    rooms = [route.start_room] if route.start_room else []
    rooms += [s.came_from for s in route.steps if s.kind == "room" and s.came_from and not rooms]
    rooms += [s.room for s in route.steps if s.kind == "room"]
    where = [i for i, r in enumerate(rooms) if colour(r) == here]
    if where and where[-1] + 1 < len(rooms):
        return Step("room", room=rooms[where[-1] + 1]), False
    if here != WHITE:
        return Step("room", room="hallway"), False
    return Step("room", room=goal_room or "hallway"), False


__all__ = ["act", "agent_step", "below_view", "near_colour", "room_centre"]
