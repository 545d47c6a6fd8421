"""Procedural houses: determinism, structure, collision (pure geometry, no GL)."""

import math

import numpy as np
import pytest

from navharness.plugins.envs.embedded.house import (
    AGENT_RADIUS, LANDMARKS, ROOM_STYLES, Door, House, Landmark, Room, generate_house,
)


def test_same_seed_same_house():
    a = generate_house("h", "r2r", 7).to_dict()
    assert generate_house("h", "r2r", 7).to_dict() == a
    assert generate_house("h", "r2r", 8).to_dict() != a


def test_house_dict_round_trip():
    h = generate_house("h", "rxr", 3)
    assert House.from_dict(h.to_dict()).to_dict() == h.to_dict()


@pytest.mark.parametrize("kind", ["r2r", "rxr"])
def test_house_structure(kind):
    for seed in range(3):
        h = generate_house(f"h{seed}", kind, seed)
        types = [r.type for r in h.rooms]
        assert types.count("hallway") == 1 and len(set(types)) == len(types)
        assert all(t in ROOM_STYLES for t in types)
        assert h.connected()
        for d in h.doors:
            a, b = h.rooms[d.a], h.rooms[d.b]
            cx, cz = d.centre
            assert a.contains(cx, cz, 1e-6) and b.contains(cx, cz, 1e-6)
            assert d.width > 2 * AGENT_RADIUS + 0.3
            # the opening really is open: no wall piece crosses its middle
            seg = h.wall_segments()
            p = np.array([cx, cz])
            ab = seg[:, 1] - seg[:, 0]
            t = np.clip(np.sum((p - seg[:, 0]) * ab, 1) / np.sum(ab * ab, 1), 0, 1)
            assert np.linalg.norm(seg[:, 0] + t[:, None] * ab - p, axis=1).min() > d.width / 2 - 1e-6
        colours = [LANDMARKS[l.name].colour for l in h.landmarks]
        assert len(colours) == len(set(colours)) >= 4
        for l in h.landmarks:
            room = h.rooms[l.room]
            assert room.contains(l.x, l.z) and h.room_at(l.x, l.z) == l.room
            assert LANDMARKS[l.name].colour != ROOM_STYLES[room.type].wall_colour
            assert all(math.dist((l.x, l.z), d.centre) > 1.3 for d in h.doors)


def test_blocked_is_miniworlds_test():
    from navharness.plugins.envs.embedded import world  # noqa: F401 - sets pyglet headless first
    from miniworld.math import intersect_circle_segs

    h = generate_house("h", "r2r", 1)
    segs3 = np.insert(h.wall_segments(), 1, 0.0, axis=2)  # [[x, 0, z], ...]
    rng = np.random.default_rng(0)
    x0, x1, z0, z1 = h.bounds
    for x, z in zip(rng.uniform(x0, x1, 400), rng.uniform(z0, z1, 400)):
        walls = bool(intersect_circle_segs(np.array([x, 0.0, z]), AGENT_RADIUS, segs3))
        ents = any(math.hypot(x - l.x, z - l.z) < AGENT_RADIUS + l.radius for l in h.landmarks)
        assert h.blocked(x, z) == (walls or ents)


def test_visible_rooms_through_doorways():
    rooms = [Room(0, "hallway", 0, 4, 0, 4), Room(1, "kitchen", 4, 8, 0, 4), Room(2, "bedroom", 8, 12, 0, 4)]
    doors = [Door(0, 1, "z", 4.0, 1.4, 2.6), Door(1, 2, "z", 8.0, 1.4, 2.6)]
    h = House("t", "r2r", 0, rooms, doors, [Landmark("red ball", 1, 6.0, 3.0, 0.0)])
    seen = h.visible_rooms(2.0, 2.0, 0.0, 90)  # looking east through both doorways
    assert [r for r, _, _ in seen] == [0, 1, 2]
    assert seen[0][1] < seen[1][1] <= seen[2][1] < 0 < seen[2][2] <= seen[1][2] < seen[0][2]  # windows narrow
    assert [r for r, _, _ in h.visible_rooms(2.0, 2.0, math.pi, 90)] == [0]  # looking west: a wall
    assert [r for r, _, _ in h.visible_rooms(2.0, 2.0, math.pi / 2, 90)] == [0]  # looking north: the door is off to the right
