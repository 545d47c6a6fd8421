"""Geodesic distances and the shortest-path follower (pure geometry, no GL)."""

import math

import numpy as np
import pytest

from navharness.plugins.envs.embedded.geodesic import Geodesic, path_length
from navharness.plugins.envs.embedded.house import Door, House, Room, generate_house
from navharness.plugins.envs.embedded.oracle import rollout


def two_rooms(doors=True) -> House:
    rooms = [Room(0, "hallway", 0, 4, 0, 4), Room(1, "kitchen", 4, 8, 0, 4)]
    return House("t", "r2r", 0, rooms, [Door(0, 1, "z", 4.0, 0.5, 1.7)] if doors else [], [])


def test_open_floor_is_euclidean():
    f = Geodesic(two_rooms()).field([(1.0, 1.0)])
    assert f.distance((3.0, 3.0)) == pytest.approx(math.dist((1, 1), (3, 3)))
    assert f.distance((1.0, 0.0, 1.0)) == 0.0


def test_detour_around_the_wall():
    f = Geodesic(two_rooms()).field([(6.0, 3.5)])
    d = f.distance((2.0, 3.5))
    # The agent (radius 0.4) must cross x = 4 at z <= 1.7 - 0.4: that bounds the detour from below.
    bound = 2 * math.dist((2.0, 3.5), (4.0, 1.3))
    assert bound <= d <= bound + 0.15
    path = f.path((2.0, 3.5))
    assert path[0] == (2.0, 3.5) and path[-1] == (6.0, 3.5)
    assert path_length(path) == pytest.approx(d)


def test_unreachable_is_infinite():
    f = Geodesic(two_rooms(doors=False)).field([(6.0, 2.0)])
    assert math.isinf(f.distance((2.0, 2.0)))


def test_geodesic_at_least_euclidean_and_paths_clear():
    h = generate_house("h", "r2r", 5)
    geo = Geodesic(h)
    mask, (x0, z0) = h.free_mask(0.1)
    ii, jj = np.nonzero(mask)
    rng = np.random.default_rng(0)
    pts = np.stack([x0 + (jj + 0.5) * 0.1, z0 + (ii + 0.5) * 0.1], 1)[rng.choice(len(ii), 40, replace=False)]
    for g in pts[:4]:
        f = geo.field([g])
        for p in pts:
            d = f.distance(p)
            assert d >= math.dist(p, g) - 1e-9
            path = f.path(p)
            assert path_length(path) == pytest.approx(d, abs=1e-6)
            assert geo.clear(np.array(path[:-1]), np.array(path[1:])).all()


def test_oracle_rollout_reaches_the_goal_efficiently():
    h = generate_house("h", "r2r", 2)
    geo = Geodesic(h)
    starts_goals = [(h.rooms[1].centre, h.rooms[-1].centre), (h.rooms[-1].centre, h.rooms[0].centre)]
    for start, goal in starts_goals:
        f = geo.field([goal])
        d0 = f.distance(start)
        gt = rollout(h, f, start[0], start[1], 1.0, 0.25, 15.0)
        locs = np.array(gt["locations"])[:, [0, 2]]
        assert gt["stopped"] and gt["actions"][-1] == 0
        assert f.distance(locs[-1]) < 0.5
        assert np.linalg.norm(np.diff(locs, axis=0), axis=1).sum() <= 1.1 * d0
