"""Generated instructions: only true facts, documented grammar, lengths, left/right."""

import math
import re
from pathlib import Path

import numpy as np
import pytest

from navharness.plugins.envs.embedded import instructions as ins
from navharness.plugins.envs.embedded.episodes import GenerationParams, generate_split
from navharness.plugins.envs.embedded.geodesic import Geodesic
from navharness.plugins.envs.embedded.house import LANDMARKS, ROOM_STYLES, House, Landmark, Room
from navharness.plugins.envs.embedded.oracle import quaternion_to_heading

DOC = (Path(ins.__file__).parent / "INSTRUCTIONS.md").read_text()
ROOM_RE = re.compile(r"\b(" + "|".join(sorted(ROOM_STYLES, key=len, reverse=True)) + r")\b")
LANDMARK_RE = re.compile(r"\b(" + "|".join(sorted(LANDMARKS, key=len, reverse=True)) + r")\b")


@pytest.fixture(scope="module", params=["r2r", "rxr"])
def split(request):
    params = GenerationParams(kind=request.param, seed=1, num_houses=2 if request.param == "r2r" else 1, episodes_per_house=4)
    episodes, gt, houses = generate_split(params, "val_seen")
    return request.param, episodes, {h.house_id: h for h in houses}


def test_every_template_and_word_is_documented():
    for table in (ins.R2R, ins.RXR):
        for key, templates in table.items():
            assert f"`{key}`" in DOC
            for t in templates:
                assert f"`{t}`" in DOC, t
    for name, style in ROOM_STYLES.items():
        for word in (name, style.wall_colour, style.floor):
            assert f"`{word}`" in DOC, word
    for name in LANDMARKS:
        assert f"`{name}`" in DOC, name
    for word in ins.NUMBER_WORDS[1:]:
        assert f"`{word}`" in DOC
    for room in ROOM_STYLES:  # names can be matched as plain substrings
        assert not any(room in lm or lm in room for lm in LANDMARKS)


def test_instructions_name_only_what_is_on_the_path(split):
    kind, episodes, houses = split
    for e in episodes:
        house = houses[e.scene_id]
        start = (e.start_position[0], e.start_position[2])
        path = Geodesic(house).field([e.goals[0]["position"]]).path(start)
        route = ins.analyse(house, path, quaternion_to_heading(e.start_rotation))
        on_path = {house.rooms[i].type for i in route.rooms}
        assert set(ROOM_RE.findall(e.instruction)) <= on_path, e.instruction
        named = set(LANDMARK_RE.findall(e.instruction))
        present = {l.name: l for l in house.landmarks}
        assert named <= set(present), e.instruction
        assert {house.rooms[present[n].room].type for n in named} <= on_path
        colours = set(re.findall(r"(\w+) walls", e.instruction))
        assert colours <= {ROOM_STYLES[t].wall_colour for t in on_path}
        goal = e.goals[0]["position"]
        if route.stop_landmark:
            lm = present[route.stop_landmark]
            assert math.dist((goal[0], goal[2]), (lm.x, lm.z)) - lm.radius <= ins.STOP_NEAR
            assert route.stop_landmark in e.instruction
        else:
            assert math.dist((goal[0], goal[2]), house.rooms[route.goal_room].centre) <= ins.CENTRE_NEAR


def test_instruction_lengths(split):
    kind, episodes, _ = split
    lo, hi = ins.WORD_RANGES[kind]
    inside = [lo <= len(e.instruction.split()) <= hi for e in episodes]
    assert sum(inside) >= 0.75 * len(inside)
    assert len({e.instruction for e in episodes}) == len(episodes)


def test_left_turn_and_left_side():
    # Facing +x, -z is on the left (MiniWorld: LEFT increases the heading, forward is (cos h, -sin h)).
    house = House("t", "r2r", 0, [Room(0, "kitchen", 0, 10, 0, 10)], [], [Landmark("red ball", 0, 3.0, 4.0, 0.0)])
    route = ins.analyse(house, [(1.0, 5.0), (5.0, 5.0), (5.0, 1.0)], start_heading=0.0)
    turns = [e for e in route.events if e.kind == "turn"]
    passes = [e for e in route.events if e.kind == "pass"]
    assert len(turns) == 1 and turns[0].direction == "left" and turns[0].angle == pytest.approx(90.0)
    assert passes[0].landmark == "red ball" and passes[0].direction == "left"
    assert route.initial_turn == pytest.approx(0.0)
    right = ins.analyse(house, [(1.0, 5.0), (5.0, 5.0), (5.0, 9.0)], start_heading=math.pi)
    assert [e.direction for e in right.events if e.kind == "turn"] == ["right"]
    assert abs(right.initial_turn) == pytest.approx(180.0)
    text = ins.r2r(house, right, np.random.default_rng(0), np.array([(1.0, 5.0), (5.0, 5.0), (5.0, 9.0)]), np.array([0, 4.0, 8.0]))
    assert text.startswith("Turn around") and "right" in text
