"""Instructions generated from a reference path: rooms traversed, turns, landmarks, stop place.

`analyse` turns the geodesic path into a `Route` of facts (only things that are there); `r2r`
and `rxr` phrase a Route with templates chosen at random. Every template is listed below and,
verbatim, in INSTRUCTIONS.md (a test keeps the two in step), which is the grammar a rule-based
reader can rely on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from navharness.plugins.envs.embedded.house import ROOM_STYLES, House

# -- templates -------------------------------------------------------------------------------
# Slots: {room} {room2} a room name; {landmark} a landmark name; {dir} left|right (a turn);
# {side} left|right (where a landmark is as you pass it); {n} a number word; {walls} a wall
# colour word; {floor} a floor description.

R2R = {
    "orient_around": ["turn around"],
    "orient": ["turn {dir}", "turn to your {dir}"],
    "orient_slight": ["turn slightly {dir}", "turn slightly to your {dir}"],
    "straight": ["walk straight ahead", "go straight"],
    "exit_into": ["walk out of the {room} into the {room2}", "exit the {room} into the {room2}",
                  "leave the {room} and go into the {room2}"],
    "exit_turn": ["exit the {room} and turn {dir} into the {room2}", "walk out of the {room} and turn {dir} into the {room2}"],
    "enter": ["enter the {room}", "go into the {room}", "walk into the {room}", "go through the doorway into the {room}"],
    "enter_turn": ["turn {dir} into the {room}", "turn {dir} and enter the {room}"],
    "turn": ["turn {dir}", "make a {dir} turn", "take a {dir}"],
    "turn_slight": ["turn slightly {dir}", "bear {dir}"],
    "turn_sharp": ["turn sharply {dir}", "make a sharp {dir} turn"],
    "turn_at": ["turn {dir} at the {landmark}"],
    "pass": ["walk past the {landmark}", "go past the {landmark}"],
    "pass_side": ["pass the {landmark} on your {side}", "walk by the {landmark} on your {side}"],
    "along_hallway": ["walk down the hallway", "go along the hallway", "continue down the hallway"],
    "across": ["walk across the {room}", "cross the {room}"],
    "stop_landmark": ["stop next to the {landmark}", "stop beside the {landmark}", "wait next to the {landmark}",
                      "stop when you reach the {landmark}"],
    "stop_centre": ["stop in the middle of the {room}", "stop in the centre of the {room}", "wait in the middle of the {room}"],
}

RXR = {
    "start": ["You are starting in the {room}, the room with {walls} walls and {floor}.",
              "You start in the {room}, which has {walls} walls and {floor}."],
    "orient_around": ["First, turn around."],
    "orient": ["First, turn {dir}.", "First, turn to your {dir}."],
    "orient_slight": ["First, turn slightly {dir}."],
    "walk": ["Walk forward about {n} meters.", "Go straight for about {n} meters.", "Move ahead roughly {n} meters."],
    "exit": ["Walk out of the {room} through the doorway.", "Leave the {room} through the doorway."],
    "enter": ["Go through the doorway into the {room}.", "Walk into the {room}.", "Enter the {room}."],
    "enter_turn": ["Turn {dir} and walk into the {room}.", "Turn {dir} into the {room}."],
    "describe": ["This room has {walls} walls and {floor}.", "The {room} has {walls} walls and {floor}."],
    "turn": ["Turn {dir}.", "Make a {dir} turn."],
    "turn_slight": ["Turn slightly {dir}.", "Bear {dir}."],
    "turn_sharp": ["Turn sharply {dir}.", "Make a sharp {dir} turn."],
    "turn_at": ["Turn {dir} at the {landmark}.", "When you reach the {landmark}, turn {dir}."],
    "pass": ["You will pass the {landmark} on your {side}.", "Walk past the {landmark}, keeping it on your {side}.",
             "Keep going past the {landmark} on your {side}."],
    "along_hallway": ["Continue down the hallway.", "Keep walking along the hallway."],
    "stop_landmark": ["Stop next to the {landmark}. That is the end of the route.",
                      "Stop beside the {landmark}; you have reached your goal.",
                      "Walk up to the {landmark} and stop next to it."],
    "stop_centre": ["Stop in the middle of the {room}. You have arrived.",
                    "Stop in the centre of the {room}; that is your goal."],
}

# r2r clauses are joined into sentences with these (the first letter of a sentence is capitalised).
R2R_JOINERS = [", then ", " and "]
NUMBER_WORDS = ["zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
                "eleven", "twelve", "thirteen", "fourteen", "fifteen", "sixteen", "seventeen", "eighteen",
                "nineteen", "twenty", "twenty-one", "twenty-two", "twenty-three", "twenty-four", "twenty-five"]
WORD_RANGES = {"r2r": (20, 40), "rxr": (60, 120)}

# Path analysis thresholds (metres, degrees)
TURN_MIN = 30.0  # smaller heading changes are not mentioned
TURN_SLIGHT = 60.0  # below: "slightly"
TURN_SHARP = 135.0  # at or above: "sharply"
TURN_MERGE = 1.0  # bends of one sign within this distance are one turn
DOOR_TURN = 1.2  # a turn this close to a doorway is phrased with the doorway
PASS_DISTANCE = 1.3  # a landmark whose surface comes this close to the path is "passed"
STOP_NEAR = 1.3  # a goal this close to a landmark's surface is "next to" it
CENTRE_NEAR = 1.0  # a goal this close to a room's centre is "in the middle"


# -- path analysis ---------------------------------------------------------------------------

@dataclass
class Event:
    at: float  # arc length along the path
    kind: str  # "door", "turn", "pass"
    room: int  # the room the event happens in (for doors: the room entered)
    direction: str = ""  # turns: left|right; passes: the landmark's side
    angle: float = 0.0  # turns: signed degrees, positive = left
    landmark: str = ""
    turn: "Event | None" = None  # doors: the turn phrased with it


@dataclass
class Route:
    rooms: list[int]  # rooms in the order traversed (start room first)
    events: list[Event]
    length: float
    initial_turn: float  # signed degrees from the start heading to the path's first direction
    goal_room: int
    stop_landmark: str | None
    stop_centre: bool
    mentioned: set[str] = field(default_factory=set)  # landmarks an instruction may name


def _heading(dx: float, dz: float) -> float:
    return math.atan2(-dz, dx)  # MiniWorld: 0 faces +x, LEFT increases it


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


def analyse(house: House, path: list[tuple[float, float]], start_heading: float) -> Route:
    pts = np.asarray(path, float)
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    keep = seg_len > 1e-9
    pts = np.concatenate([pts[:1], pts[1:][keep]])
    seg, seg_len = seg[keep], seg_len[keep]
    cum = np.concatenate([[0.0], np.cumsum(seg_len)])
    length = float(cum[-1])

    # Dense samples, each labelled with its room; runs shorter than 0.4 m are doorway jitter.
    s = np.linspace(0.0, length, max(2, int(length / 0.05) + 1))
    xz = np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], 1)
    labels = [house.room_at(x, z) for x, z in xz]
    runs: list[list] = []  # [room, start, end]
    for si, lab in zip(s, labels):
        if runs and runs[-1][0] == lab:
            runs[-1][2] = si
        else:
            runs.append([lab, si, si])
    runs = [r for r in runs if r[2] - r[1] >= 0.4 or r is runs[0] or r is runs[-1]]
    merged: list[list] = []
    for r in runs:
        if merged and merged[-1][0] == r[0]:
            merged[-1][2] = r[2]
        else:
            merged.append(r)
    rooms = [int(r[0]) for r in merged]
    doors = [Event(float(r[1]), "door", int(r[0])) for r in merged[1:]]

    # Turns: signed heading change at each bend, bends of one sign close together summed.
    heads = [_heading(*d) for d in seg]
    bends = [(float(cum[i + 1]), _wrap_deg(math.degrees(heads[i + 1] - heads[i]))) for i in range(len(heads) - 1)]
    groups: list[list[float]] = []  # [start, end, total angle]
    for at, ang in bends:
        if abs(ang) < 1e-6:
            continue
        if groups and at - groups[-1][1] <= TURN_MERGE and math.copysign(1, ang) == math.copysign(1, groups[-1][2]):
            groups[-1][1], groups[-1][2] = at, groups[-1][2] + ang
        else:
            groups.append([at, at, ang])
    turns = []
    for start, end, ang in groups:
        if abs(ang) >= TURN_MIN:
            at = (start + end) / 2
            room = labels[min(len(labels) - 1, int(np.searchsorted(s, at)))]
            turns.append(Event(at, "turn", int(room), "left" if ang > 0 else "right", ang))

    # A turn near a doorway is said with the doorway ("turn left into the kitchen").
    for d in doors:
        near = [t for t in turns if abs(t.at - d.at) <= DOOR_TURN and t.turn is None]
        if near:
            t = min(near, key=lambda t: abs(t.at - d.at))
            d.turn = t
            t.turn = d  # marks the turn as taken
    free_turns = [t for t in turns if t.turn is None]

    goal = pts[-1]
    goal_room = rooms[-1]
    stop_landmark = None
    near = [(math.dist(goal, (l.x, l.z)) - l.radius, l) for l in house.landmarks if l.room == goal_room]
    near = [(d, l) for d, l in near if d <= STOP_NEAR]
    if near:
        stop_landmark = min(near, key=lambda t: t[0])[1].name
    centre = house.rooms[goal_room].centre
    stop_centre = stop_landmark is None and math.dist(goal, centre) <= CENTRE_NEAR

    # Landmarks passed: close to the path, in the room the path is in there, not the stop one.
    passes = []
    for l in house.landmarks:
        if l.name == stop_landmark:
            continue
        d = np.hypot(xz[:, 0] - l.x, xz[:, 1] - l.z) - l.radius
        d[np.asarray(labels) != l.room] = np.inf  # only seen from inside its room
        i = int(np.argmin(d))
        if d[i] > PASS_DISTANCE or s[i] < 0.5 or s[i] > length - 0.5:
            continue
        k = min(max(int(np.searchsorted(cum, s[i], side="right")) - 1, 0), len(seg) - 1)
        ux, uz = seg[k] / seg_len[k]
        vx, vz = l.x - xz[i, 0], l.z - xz[i, 1]
        side = "left" if vx * uz - vz * ux > 0 else "right"  # left of (ux, uz) is (uz, -ux)
        passes.append(Event(float(s[i]), "pass", l.room, side, landmark=l.name))

    # The first direction: over the first metre, so a jamb-hugging bend does not count.
    k = int(np.searchsorted(cum, min(1.0, length), side="left"))
    k = min(max(k, 1), len(pts) - 1)
    first = _heading(*(pts[k] - pts[0])) if length > 0 else start_heading
    initial = _wrap_deg(math.degrees(first - start_heading))

    events = sorted(doors + free_turns + passes, key=lambda e: (e.at, ["door", "turn", "pass"].index(e.kind)))
    mentioned = {e.landmark for e in passes}
    if stop_landmark:
        mentioned.add(stop_landmark)
    return Route(rooms, events, length, initial, goal_room, stop_landmark, stop_centre, mentioned)


# -- phrasing --------------------------------------------------------------------------------

def _pick(rng: np.random.Generator, options: list[str]) -> str:
    return options[int(rng.integers(0, len(options)))]


def _turn_key(angle: float) -> str:
    a = abs(angle)
    return "turn_slight" if a < TURN_SLIGHT else "turn_sharp" if a >= TURN_SHARP else "turn"


def _orient_key(angle: float) -> str | None:
    a = abs(angle)
    if a < TURN_MIN:
        return None
    return "orient_slight" if a < TURN_SLIGHT else "orient_around" if a >= TURN_SHARP else "orient"


def _words(text: str) -> int:
    return len(text.split())


def _landmark_at_turn(house: House, route: Route, turn: Event, path_xz: np.ndarray, cum: np.ndarray) -> str | None:
    """A landmark within 1.5 m of where a turn happens, in the same room (for "turn left at the X")."""
    x = float(np.interp(turn.at, cum, path_xz[:, 0]))
    z = float(np.interp(turn.at, cum, path_xz[:, 1]))
    best = None
    for l in house.landmarks:
        d = math.dist((x, z), (l.x, l.z)) - l.radius
        if l.room == turn.room and d <= 1.5 and l.name != route.stop_landmark and (best is None or d < best[0]):
            best = (d, l.name)
    return best[1] if best else None


@dataclass
class _Clause:
    text: str
    optional: int = 0  # 0 essential; higher numbers are dropped first when too long


def _turn_landmarks(house: House, route: Route, path_xz: np.ndarray, cum: np.ndarray) -> dict[int, str]:
    """Turns (by event index) that are said as "turn {dir} at the {landmark}"."""
    out = {}
    for i, e in enumerate(route.events):
        if e.kind == "turn" and _turn_key(e.angle) == "turn":
            lm = _landmark_at_turn(house, route, e, path_xz, cum)
            if lm:
                out[i] = lm
    return out


def r2r(house: House, route: Route, rng: np.random.Generator, path_xz: np.ndarray, cum: np.ndarray) -> str:
    """A concise R2R-style instruction (about 20-40 words)."""
    name = house.room_name
    at_turn = _turn_landmarks(house, route, path_xz, cum)
    clauses: list[_Clause] = []
    ok = _orient_key(route.initial_turn)
    if ok:
        clauses.append(_Clause(_pick(rng, R2R[ok]).format(dir="left" if route.initial_turn > 0 else "right")))
    first_straight = route.events[0].at if route.events else route.length
    if first_straight >= 1.5:
        clauses.append(_Clause(_pick(rng, R2R["straight"]), optional=3))
    doors_seen = 0
    said_in_room: set[int] = set()
    for i, e in enumerate(route.events):
        if e.kind == "door":
            prev = route.rooms[doors_seen]
            doors_seen += 1
            t = e.turn
            if doors_seen == 1:
                if t is not None and abs(t.angle) >= TURN_SLIGHT:
                    text = _pick(rng, R2R["exit_turn"]).format(room=name(prev), dir=t.direction, room2=name(e.room))
                else:
                    text = _pick(rng, R2R["exit_into"]).format(room=name(prev), room2=name(e.room))
            elif t is not None and abs(t.angle) >= TURN_SLIGHT:
                text = _pick(rng, R2R["enter_turn"]).format(dir=t.direction, room=name(e.room))
            else:
                text = _pick(rng, R2R["enter"]).format(room=name(e.room))
            clauses.append(_Clause(text))
            # Filler for a long stretch with nothing to say until the next doorway or the stop.
            nxt = route.events[i + 1].at if i + 1 < len(route.events) else route.length
            key = "along_hallway" if name(e.room) == "hallway" else "across"
            if nxt - e.at > 3.0 and e.room not in said_in_room and not (key == "across" and e.room == route.goal_room):
                said_in_room.add(e.room)
                clauses.append(_Clause(_pick(rng, R2R[key]).format(room=name(e.room)), optional=3))
        elif e.kind == "turn":
            if i in at_turn:
                route.mentioned.add(at_turn[i])
                text = _pick(rng, R2R["turn_at"]).format(dir=e.direction, landmark=at_turn[i])
            else:
                text = _pick(rng, R2R[_turn_key(e.angle)]).format(dir=e.direction)
            clauses.append(_Clause(text))
        elif e.kind == "pass" and e.landmark not in at_turn.values():
            key = "pass_side" if rng.random() < 0.5 else "pass"
            clauses.append(_Clause(_pick(rng, R2R[key]).format(landmark=e.landmark, side=e.direction), optional=2))
    if route.stop_landmark:
        clauses.append(_Clause(_pick(rng, R2R["stop_landmark"]).format(landmark=route.stop_landmark)))
    else:
        clauses.append(_Clause(_pick(rng, R2R["stop_centre"]).format(room=name(route.goal_room))))

    hi = WORD_RANGES["r2r"][1]
    for level in (3, 2):
        if sum(_words(c.text) for c in clauses) <= hi:
            break
        clauses = [c for c in clauses if c.optional < level]
    text = _join_r2r(clauses, rng)
    _drop_unmentioned(route, text)
    return text


def _join_r2r(clauses: list[_Clause], rng: np.random.Generator) -> str:
    sentences, i = [], 0
    while i < len(clauses):
        n = min(len(clauses) - i, int(rng.integers(1, 3)))
        parts = [c.text for c in clauses[i:i + n]]
        joiner = _pick(rng, R2R_JOINERS)
        if any(" and " in p for p in parts):
            joiner = R2R_JOINERS[0]  # never "A and B and C"
        s = parts[0] if n == 1 else joiner.join(parts)
        sentences.append(s[0].upper() + s[1:] + ".")
        i += n
    return " ".join(sentences)


def _number(meters: float) -> str:
    n = max(1, min(len(NUMBER_WORDS) - 1, int(round(meters))))
    return NUMBER_WORDS[n]


def rxr(house: House, route: Route, rng: np.random.Generator, path_xz: np.ndarray, cum: np.ndarray) -> str:
    """A detailed RxR-style instruction (about 60-120 words)."""
    name = house.room_name
    at_turn = _turn_landmarks(house, route, path_xz, cum)

    def looks(room: int) -> dict:
        st = ROOM_STYLES[name(room)]
        return {"walls": st.wall_colour, "floor": st.floor}

    out: list[tuple[str, int]] = []  # (sentence, optional level)
    out.append((_pick(rng, RXR["start"]).format(room=name(route.rooms[0]), **looks(route.rooms[0])), 0))
    ok = _orient_key(route.initial_turn)
    if ok:
        out.append((_pick(rng, RXR[ok]).format(dir="left" if route.initial_turn > 0 else "right"), 0))
    last = 0.0
    doors_seen = 0

    def walk_to(at: float) -> None:
        nonlocal last
        if at - last >= 1.5:
            out.append((_pick(rng, RXR["walk"]).format(n=_number(at - last)), 1))
        last = at

    for i, e in enumerate(route.events):
        if e.kind == "door":
            prev = route.rooms[doors_seen]
            doors_seen += 1
            walk_to(e.at)
            if doors_seen == 1:
                out.append((_pick(rng, RXR["exit"]).format(room=name(prev)), 0))
            t = e.turn
            if t is not None and abs(t.angle) >= TURN_SLIGHT:
                out.append((_pick(rng, RXR["enter_turn"]).format(dir=t.direction, room=name(e.room)), 0))
            else:  # right after "... through the doorway." the doorway is not said twice
                options = RXR["enter"][1:] if doors_seen == 1 else RXR["enter"]
                out.append((_pick(rng, options).format(room=name(e.room)), 0))
            out.append((_pick(rng, RXR["describe"]).format(room=name(e.room), **looks(e.room)), 2))
            if name(e.room) == "hallway" and e.room != route.goal_room:
                out.append((_pick(rng, RXR["along_hallway"]), 3))
        elif e.kind == "turn":
            walk_to(e.at)
            if i in at_turn:
                route.mentioned.add(at_turn[i])
                out.append((_pick(rng, RXR["turn_at"]).format(dir=e.direction, landmark=at_turn[i]), 0))
            else:
                out.append((_pick(rng, RXR[_turn_key(e.angle)]).format(dir=e.direction), 0))
        elif e.kind == "pass" and e.landmark not in at_turn.values():
            out.append((_pick(rng, RXR["pass"]).format(landmark=e.landmark, side=e.direction), 1))
    walk_to(route.length)
    if route.stop_landmark:
        out.append((_pick(rng, RXR["stop_landmark"]).format(landmark=route.stop_landmark), 0))
    else:
        out.append((_pick(rng, RXR["stop_centre"]).format(room=name(route.goal_room)), 0))

    hi = WORD_RANGES["rxr"][1]
    for level in (3, 2, 1):
        if sum(_words(t) for t, _ in out) <= hi:
            break
        out = [(t, o) for t, o in out if o < level]
    text = " ".join(t for t, _ in out)
    _drop_unmentioned(route, text)
    return text


def _drop_unmentioned(route: Route, text: str) -> None:
    """Keep `route.mentioned` to the landmarks the final text names (clauses may have been cut)."""
    route.mentioned = {m for m in route.mentioned if m in text}


def generate(house: House, path: list[tuple[float, float]], start_heading: float, kind: str,
             rng: np.random.Generator) -> tuple[str, Route]:
    route = analyse(house, path, start_heading)
    pts = np.asarray(path, float)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    text = (r2r if kind == "r2r" else rxr)(house, route, rng, pts, cum)
    return text, route
