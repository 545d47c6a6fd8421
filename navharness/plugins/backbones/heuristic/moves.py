"""Movement building blocks shared by every step: the decision context, turning and
walking toward a point with the floor kept clear, looking around, and getting unstuck.

The heuristic keeps no state between calls. What a manoeuvre needs from earlier calls it
reads back from the execution records of the active goal, whose notes are its own earlier
replies: a bracketed tag first ("[scan 120]", "[through]", "[sidestep]", ...), and a list
of nearby objects ("{objects x,z; ...}") that later calls move along with what was executed.
Bearings are degrees, positive to the right; points are metres, x right and z ahead.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from navharness.plugins.backbones.heuristic.instructions import Route, Step
from navharness.plugins.backbones.heuristic.requests import Event
from navharness.plugins.backbones.heuristic.vision import COLOURS, WHITE, View

CLEARANCE = 0.6  # metres kept between the camera and a wall ahead (body radius 0.4 + margin)
SCAN_STEP = 60.0  # degrees turned per look around
FULL_SCAN = 330.0  # degrees of looking around after which a target counts as not found


@dataclass
class Plan:
    """A Visuomotor decision."""

    actions: list[tuple[str, int]]
    note: str  # the reasoning; starts with a [tag] that later calls read back
    observation: str = ""
    completes: bool = False  # the step is done once these movements have run
    stops: bool = False  # ... and it is the end of the route
    stuck: bool = False  # the step does not fit the scene (target not found)
    direct: bool = False  # the movements walk straight at their target (not around, not only turning)
    hemmed: bool = False  # nothing is open ahead: the movements step sideways, blind


@dataclass
class Context:
    route: Route
    step: Step
    final: bool
    view: View | None
    events: list[Event] = field(default_factory=list)  # this goal's execution records, in order
    turn_degrees: float = 15.0
    forward_metres: float = 0.25
    max_batch: int = 20

    # -- the history of this goal ------------------------------------------------------------
    @property
    def last_note(self) -> str:
        return self.events[-1].note if self.events else ""

    def walked(self) -> float:
        return sum(e.advanced for e in self.events) * self.forward_metres

    def scanned(self) -> float:
        """Degrees turned by the trailing run of look-around batches."""
        total = 0.0
        for e in reversed(self.events):
            untagged_turn = not e.note and e.turned and not e.advanced  # a record without notes
            if not (e.note.startswith("[scan") or untagged_turn):
                break
            total += abs(e.turned) * self.turn_degrees
        return total

    def colour(self, room: str) -> int:
        word = self.route.colour_of(room)
        return COLOURS.index(word) if word in COLOURS else -1

    # -- movements ---------------------------------------------------------------------------
    def turns(self, degrees: float) -> list[tuple[str, int]]:
        """Turn steps for `degrees` (positive to the left)."""
        n = int(round(abs(degrees) / self.turn_degrees))
        return [("LEFT" if degrees > 0 else "RIGHT", n)] if n else []

    def steps(self, metres: float) -> int:
        return max(0, int(math.floor(metres / self.forward_metres + 1e-6)))

    def batch(self, *parts: list[tuple[str, int]]) -> list[tuple[str, int]]:
        """Join parts, drop empty ones, merge neighbours, cap at max_batch primitives."""
        out: list[list] = []
        room = self.max_batch
        for part in parts:
            for name, n in part:
                n = min(n, room)
                if n <= 0:
                    continue
                if out and out[-1][0] == name:
                    out[-1][1] += n
                else:
                    out.append([name, n])
                room -= n
        return [(a, n) for a, n in out]


def describe(view: View | None) -> str:
    if view is None:
        return "no image"
    counts = {COLOURS[k]: view.fraction(k) for k in range(len(COLOURS))}
    walls = ", ".join(f"{name} {int(100 * f)}%" for name, f in sorted(counts.items(), key=lambda t: -t[1]) if f >= 0.05)
    return f"walls: {walls or 'none'}; free floor ahead {view.free_ahead():.1f} m"


def quantised(ctx: Context, bearing: float) -> float:
    """The right-positive bearing a turn toward `bearing` ends up at, in whole turn steps."""
    return round(bearing / ctx.turn_degrees) * ctx.turn_degrees


def turn_to(ctx: Context, bearing: float) -> list[tuple[str, int]]:
    """Turn steps toward a right-positive bearing."""
    return ctx.turns(-bearing)


def go_toward(ctx: Context, bearing: float, metres: float, note: str) -> Plan:
    """Movements toward a point at `bearing`, `metres` away, kept clear of what is in view:
    straight there if the floor is free, else around by the open direction nearest to it."""
    view = ctx.view
    q = quantised(ctx, bearing)
    if abs(q) > 44:  # the way there is out of view: turn and look first
        return Plan(turn_to(ctx, q), f"{note}; turning toward it first")
    turns = turn_to(ctx, q)
    room = ctx.max_batch - sum(n for _, n in turns)
    n = min(ctx.steps(metres), ctx.steps(view.free_towards(q) - CLEARANCE), room)
    if n >= 1 or metres < ctx.forward_metres:
        return Plan(ctx.batch(turns, [("FORWARD", n)]), f"{note}; walking {n * ctx.forward_metres:g} m", direct=True)
    options = [(abs(b - q), b) for b in range(-45, 46, 15) if view.free_towards(b) >= CLEARANCE + ctx.forward_metres]
    if options:
        b = min(options)[1]
        k = min(3, ctx.steps(view.free_towards(b) - CLEARANCE))
        return Plan(ctx.batch(turn_to(ctx, b), [("FORWARD", k)]), f"{note}; blocked that way, going around by {b:+d} deg")
    return _step_past(ctx, q, note)


def _step_past(ctx: Context, bearing: float, note: str) -> Plan:
    """Nothing open in view (something right in front): step sideways past it, blind, on the
    side away from a known object (else toward the target's side) and keep to that side on
    the next tries; a collision on the way is handled by the next call."""
    view = ctx.view
    last = ctx.events[-1].note if ctx.events else ""
    blocker = blocking_object(view, bearing)
    if "stepping right past it" in last or "stepping left past it" in last:
        right = "stepping right" in last
    elif blocker is not None:
        right = blocker[0] < 0
    else:
        right = bearing > 0 or (bearing == 0 and view.free_towards(45.0) >= view.free_towards(-45.0))
    side = -90.0 if right else 90.0
    return Plan(ctx.batch(ctx.turns(side), [("FORWARD", ctx.steps(0.5))], ctx.turns(-side)),
                f"{note}; blocked all around ahead: stepping {'right' if right else 'left'} past it", hemmed=True)


def recall(event: Event, turn_degrees: float = 15.0, forward_metres: float = 0.25) -> list[tuple[float, float]]:
    """The objects an earlier note listed, moved into the agent's frame after what ran since
    (blocked steps taken as the last forward steps)."""
    m = re.search(r"\{objects ([^}]*)\}", event.note)
    if not m:
        return []
    points = []
    for pair in m.group(1).split(";"):
        try:
            x, z = (float(v) for v in pair.split(","))
        except ValueError:
            continue
        points.append((x, z))
    unblocked = event.advanced
    for action, n in event.executed:
        if action in ("LEFT", "RIGHT"):
            a = math.radians(n * turn_degrees) * (1 if action == "RIGHT" else -1)
            c, s = math.cos(a), math.sin(a)
            points = [(x * c - z * s, x * s + z * c) for x, z in points]
        elif action == "FORWARD":
            k = min(n, unblocked)
            unblocked -= k
            points = [(x, z - k * forward_metres) for x, z in points]
    return [(x, z) for x, z in points if -1.0 < z < 4.0 and abs(x) < 4.0]


def blocking_object(view: View, bearing: float) -> tuple[float, float] | None:
    """The nearest object (seen now or remembered) in the strip toward `bearing`."""
    u = (math.sin(math.radians(bearing)), math.cos(math.radians(bearing)))
    ahead = [(x * u[0] + z * u[1], (x, z)) for x, z in view.object_points() + view.remembered
             if x * u[0] + z * u[1] > 0 and abs(x * u[1] - z * u[0]) <= 0.9]
    return min(ahead)[1] if ahead else None


def repeats(ctx: Context, note: str) -> int:
    """How often this goal's earlier notes said exactly this (objects aside)."""
    core = note.split(" {objects")[0]
    return sum(1 for e in ctx.events if e.note.split(" {objects")[0] == core)


def sidestep(ctx: Context) -> Plan:
    """Something blocked the last movements: head for the most open direction in view, or
    turn away when a sidestep was blocked too."""
    view = ctx.view
    repeated = len(ctx.events) >= 2 and ctx.events[-2].note.startswith("[sidestep") and ctx.events[-2].blocked
    # Straight on is what just failed, whatever the view says: pick an oblique way.
    options = sorted((view.free_towards(b) - 0.02 * abs(b), b) for b in (-45, -30, 30, 45))
    free, bearing = options[-1]
    if repeated or free < 1.0:
        right = view.free_towards(40.0) > view.free_towards(-40.0)
        return Plan(ctx.turns(-90.0 if right else 90.0), "[sidestep] blocked: turning away from the obstacle")
    n = min(3, ctx.steps(free - CLEARANCE))
    return Plan(ctx.batch(turn_to(ctx, bearing), [("FORWARD", n)]),
                f"[sidestep] blocked on the last move: moving {n * ctx.forward_metres:g} m toward open floor at {bearing:+d} deg")


def turned_as_told(ctx: Context) -> float:
    """Degrees turned by this goal's own turning (not while walking around things)."""
    return sum(e.turned for e in ctx.events if e.note.startswith("[turn")) * ctx.turn_degrees


def walk_on(ctx: Context, metres: float, note: str) -> Plan:
    """Walk ahead along the open direction nearest the heading (corridor following)."""
    view = ctx.view
    bearing = open_bearing(view, 30.0, keep=WHITE if in_corridor(view) else -1)
    q = quantised(ctx, bearing)
    free = view.free_towards(q)
    n = min(ctx.steps(min(metres, free - CLEARANCE)), 16)
    if n <= 0:
        return go_toward(ctx, bearing, min(metres, 1.0), note)
    return Plan(ctx.batch(turn_to(ctx, q), [("FORWARD", n)]), f"{note}; {n * ctx.forward_metres:g} m now (free {free:.1f} m)",
                direct=True)


def open_bearing(view: View, within: float, keep: int = -1) -> float:
    """Bearing of the farthest visible floor within `within` degrees of the heading; with
    `keep`, only where the far wall has that colour (stay in this room: along a hallway,
    not through the doorway across it)."""
    lo, hi = int(view.column(-within)), int(math.ceil(view.column(within)))
    depth = view.depth[lo:hi].copy()
    depth[view.base[lo:hi] >= view.h] = 0.0
    if keep >= 0 and (view.wall[lo:hi] == keep).any():
        depth[view.wall[lo:hi] != keep] = 0.0
    if not len(depth) or depth.max() <= 0:
        return 0.0
    best = depth.max()
    cols = [c for c in range(len(depth)) if depth[c] >= 0.9 * best]
    return view.bearing(lo + (cols[0] + cols[-1]) / 2 + 0.5)


def in_corridor(view: View) -> bool:
    return view.fraction(WHITE) >= 0.5 and float(view.depth.max()) >= 4.0


def scan(ctx: Context, what: str, prefer_left: bool = True) -> Plan:
    done = ctx.scanned()
    if done >= FULL_SCAN:
        return Plan(explore_moves(ctx), f"[explore] {what} not seen after turning {done:g} degrees: moving to open floor",
                    stuck=True)
    angle = SCAN_STEP if prefer_left else -SCAN_STEP
    return Plan(ctx.turns(angle), f"[scan {done + SCAN_STEP:g}] {what} not in view: looking {'left' if prefer_left else 'right'}")


def explore_moves(ctx: Context) -> list[tuple[str, int]]:
    view = ctx.view
    bearing = open_bearing(view, 44.0)
    q = quantised(ctx, bearing)
    n = min(ctx.steps(view.free_towards(q) - CLEARANCE), 12)
    return ctx.batch(turn_to(ctx, q), [("FORWARD", n)]) if n > 0 else ctx.turns(90)


def remember_objects(view: View) -> str:
    """The note suffix listing the objects near the agent, seen now or remembered."""
    points: list[tuple[float, float]] = []
    for p in view.object_points() + view.remembered:
        if all(math.dist(p, q) > 0.6 for q in points):
            points.append(p)
    return " {objects " + "; ".join(f"{x:.1f},{z:.1f}" for x, z in points[:6]) + "}" if points else ""
