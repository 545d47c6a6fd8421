"""Reading a navigation instruction into ordered steps.

The embedded benchmark phrases its instructions from a small documented grammar (its
INSTRUCTIONS.md): R2R-style clauses joined by ", then " / " and ", RxR-style sentences.
`parse` matches each clause against patterns for that grammar and compiles the clauses into
the steps a Goal Agent hands out one at a time: orient, enter a room, turn, walk, stop.
Clauses that only describe (the start room, wall colours) become knowledge, not steps;
fillers ("go straight", "walk down the hallway") become hints on the step they lead to.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from navharness.plugins.backbones.heuristic.appearance import (
    LANDMARK_NAMES,
    ROOM_COLOURS,
    ROOM_NAMES,
)

ORIENT_ANGLES = {"around": 180, "plain": 90, "slight": 45}
TURN_ANGLES = {"plain": 90, "slight": 45, "sharp": 135}
NUMBERS = {w: i for i, w in enumerate(
    "zero one two three four five six seven eight nine ten eleven twelve thirteen fourteen fifteen "
    "sixteen seventeen eighteen nineteen twenty".split())}
NUMBERS.update({f"twenty-{w}": 20 + i for w, i in NUMBERS.items() if 1 <= i <= 9})


@dataclass(frozen=True)
class Step:
    kind: str  # orient | turn | room | approach | stop_landmark | stop_centre | stop_walk (| explore)
    angle: int = 0  # orient/turn: degrees, positive to the left
    room: str = ""  # room: the room to enter; stop_centre: the goal room; else the room it happens in
    came_from: str = ""  # room: the room being left
    side: str = ""  # room: the way the path turns at the doorway (left|right)
    landmark: str = ""  # approach/stop_landmark
    metres: float = 0.0  # walk: distance; others: how far ahead the instruction puts it
    hints: tuple[str, ...] = ()  # fillers that lead to this step ("go straight", ...)
    text: str = ""  # the instruction's own words

    @property
    def is_stop(self) -> bool:
        return self.kind in ("stop_landmark", "stop_centre", "stop_walk")


@dataclass
class Route:
    steps: list[Step]
    start_room: str = ""  # when the instruction says where it starts
    colours: dict[str, str] = field(default_factory=dict)  # room -> wall colour word

    def colour_of(self, room: str) -> str:
        return self.colours.get(room) or ROOM_COLOURS.get(room, "")


# -- clause patterns ------------------------------------------------------------------------
_ROOM = "(?P<{0}>" + "|".join(re.escape(r) for r in ROOM_NAMES) + "|[a-z]+(?: [a-z]+)?)"
_LM = "(?P<landmark>" + "|".join(re.escape(n) for n in LANDMARK_NAMES) + "|[a-z]+(?: [a-z]+)?)"
_DIR = "(?P<dir>left|right)"
_SIDE = "(?P<side>left|right)"
_SLOTS = {"room": _ROOM.format("room"), "room2": _ROOM.format("room2"), "landmark": _LM, "dir": _DIR,
          "side": _SIDE, "n": r"(?P<n>[a-z]+(?:-[a-z]+)?|\d+)", "walls": r"(?P<walls>[a-z]+)", "floor": r"(?P<floor>[a-z ]+?)"}

# (clause kind, patterns); checked in this order, each against a whole clause.
CLAUSES: list[tuple[str, list[str]]] = [
    ("start", ["you are starting in the {room}, the room with {walls} walls and {floor}",
               "you start in the {room}, which has {walls} walls and {floor}"]),
    ("describe", ["this room has {walls} walls and {floor}", "the {room} has {walls} walls and {floor}"]),
    ("exit_turn", ["(?:exit|walk out of) the {room} and turn {dir} into the {room2}"]),
    ("exit_into", ["(?:walk out of|exit) the {room} into the {room2}", "leave the {room} and go into the {room2}"]),
    ("exit", ["(?:walk out of|exit|leave) the {room}(?: through the doorway)?"]),
    ("enter_turn", ["turn {dir} (?:and (?:enter|walk into) |into )the {room}"]),
    ("enter", ["(?:enter|go into|walk into|go through the doorway into) the {room}"]),
    ("orient_around", ["(?:first, )?turn around"]),
    ("turn_at", ["turn {dir} at the {landmark}", "when you reach the {landmark}, turn {dir}"]),
    ("turn_slight", ["(?:first, )?turn slightly (?:to your )?{dir}", "bear {dir}"]),
    ("turn_sharp", ["turn sharply {dir}", "make a sharp {dir} turn"]),
    ("turn", ["(?:first, )?turn (?:to your )?{dir}", "make a {dir} turn", "take a {dir}"]),
    ("straight", ["walk straight ahead", "go straight"]),
    ("walk", ["(?:walk forward|go straight for|move ahead roughly|move ahead|walk) (?:about )?{n} (?:meters?|metres?|m)"]),
    ("along", ["(?:walk down|go along|continue down|keep walking along) the hallway"]),
    ("across", ["(?:walk across|cross) the {room}"]),
    ("pass", ["(?:pass|walk by|keep going past|walk past|go past|you will pass) the {landmark}(?:,? (?:on|keeping it on) your {side})?"]),
    ("stop_landmark", ["(?:stop next to|stop beside|wait next to|stop when you reach) the {landmark}",
                       "walk up to the {landmark} and stop next to it"]),
    ("stop_centre", ["(?:stop|wait) in the (?:middle|centre|center) of the {room}"]),
    ("stop", ["(?:and )?stop(?: there| here)?", "stop at the end"]),
    ("end", ["that is the end of the route", "you have reached your goal", "you have arrived", "that is your goal"]),
]
_COMPILED = [(kind, [re.compile(p.format(**_SLOTS) + "$") for p in patterns]) for kind, patterns in CLAUSES]


def match_clause(text: str) -> tuple[str, dict[str, str]] | None:
    """(kind, slots) of one clause, or None."""
    text = text.strip(" .,;").lower()
    for kind, patterns in _COMPILED:
        for p in patterns:
            m = p.match(text)
            if m:
                return kind, {k: v for k, v in m.groupdict().items() if v}
    return None


def split_clauses(instruction: str) -> list[tuple[str, dict[str, str], str]]:
    """The instruction as (kind, slots, words) clauses, in order; unknown words are skipped.

    A piece is matched whole first ("exit the kitchen and turn left into the hallway" is one
    clause) and split on " and " only when the whole does not match.
    """
    out = []
    text = re.sub(r"\s+", " ", instruction.strip())
    for sentence in re.split(r"(?<=[.;!?])\s+", text):
        sentence = sentence.strip().rstrip(".;!?")
        if not sentence:
            continue
        whole = match_clause(sentence)
        if whole and whole[0] in ("start", "describe"):
            out.append((*whole, sentence))
            continue
        for piece in re.split(r", then |; ", sentence):
            out += _pieces(piece)
    return out


def _pieces(piece: str) -> list[tuple[str, dict[str, str], str]]:
    m = match_clause(piece)
    if m:
        return [(*m, piece.strip())]
    if " and " in piece:
        head, _, tail = piece.partition(" and ")
        return _pieces(head) + _pieces(tail)
    if ", " in piece:  # a comma we do not know: try the parts
        head, _, tail = piece.partition(", ")
        return _pieces(head) + _pieces(tail)
    return []


def _signed(direction: str, degrees: int) -> int:
    return degrees if direction == "left" else -degrees


def _number(word: str) -> float:
    return float(word) if word.isdigit() else float(NUMBERS.get(word, 0))


def parse(instruction: str) -> Route:
    """The instruction's steps, in order, ending with its stop (a stop is always added)."""
    route = Route([])
    steps = route.steps
    hints: list[str] = []
    walked = 0.0
    room = ""  # the room the path is in now
    first = True

    def add(step: Step) -> None:
        nonlocal hints, walked
        steps.append(replace(step, hints=tuple(hints), metres=step.metres or walked))
        hints, walked = [], 0.0

    for kind, slot, words in split_clauses(instruction):
        d = slot.get("dir", "")
        if kind == "start":
            room = route.start_room = slot["room"]
            route.colours[room] = slot["walls"]
        elif kind == "describe":
            route.colours[slot.get("room") or room] = slot["walls"]
        elif kind in ("exit", "exit_into", "exit_turn"):
            room = room or slot["room"]
            route.start_room = route.start_room or slot["room"]
            if "room2" in slot:
                add(Step("room", room=slot["room2"], came_from=slot["room"], side=d, text=words))
                room = slot["room2"]
            else:
                hints.append(words)  # the room it leads into comes in the next clause
        elif kind in ("enter", "enter_turn"):
            came_from = room if room != slot["room"] else ""
            add(Step("room", room=slot["room"], came_from=came_from, side=d, text=words))
            room = slot["room"]
        elif kind == "orient_around":
            add(Step("orient", angle=180, room=room, text=words))
        elif kind in ("turn", "turn_slight", "turn_sharp"):
            size = {"turn": "plain", "turn_slight": "slight", "turn_sharp": "sharp"}[kind]
            if first and not steps:  # the first clause turns on the spot: an orientation
                add(Step("orient", angle=_signed(d, ORIENT_ANGLES[size]), room=room, text=words))
            else:
                add(Step("turn", angle=_signed(d, TURN_ANGLES.get(size, 90)), room=room, text=words))
        elif kind == "turn_at":
            add(Step("approach", landmark=slot["landmark"], room=room, text=words))
            add(Step("turn", angle=_signed(d, 90), room=room, text=words))
        elif kind == "walk":
            walked += _number(slot["n"])
            hints.append(words)
        elif kind in ("straight", "along", "across", "pass"):
            hints.append(words)
        elif kind == "stop_landmark":
            add(Step("stop_landmark", landmark=slot["landmark"], room=room, text=words))
        elif kind == "stop_centre":
            add(Step("stop_centre", room=slot["room"], text=words))
        elif kind == "stop" and not (steps and steps[-1].is_stop):
            add(Step("stop_walk", room=room, text=words))
        first = first and kind in ("start", "describe")
    if not steps or not steps[-1].is_stop:
        add(Step("stop_walk", room=room, text="stop at the end of the route"))
    # After entering a corridor with a turn, the turn is made in the corridor.
    out: list[Step] = []
    for step in steps:
        out.append(step)
        if step.kind == "room" and step.side and step.room == "hallway":
            out.append(Step("turn", angle=_signed(step.side, 90), room="hallway", text=f"turn {step.side} into the hallway"))
    route.steps = out
    return route
