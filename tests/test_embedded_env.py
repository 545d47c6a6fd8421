"""The embedded EpisodeEnv: observations, execution records, budget, STOP, oracle, rendering (64x48)."""

import math
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from navharness import registry
from navharness.plugins.envs.embedded.environment import EmbeddedEnvConfig, EmbeddedEnvironment
from navharness.plugins.envs.embedded.house import House, Room
from navharness.plugins.envs.embedded.oracle import heading_to_quaternion
from navharness.plugins.envs.embedded.topdown import render_topdown
from navharness.types import Action, Episode

F, L, R, S = Action.FORWARD, Action.LEFT, Action.RIGHT, Action.STOP
CONF = Path(__file__).resolve().parents[1] / "conf" / "env"
SMALL = dict(width=64, height=48, num_houses=2, episodes_per_house=2, seed=5)


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    e = EmbeddedEnvironment(EmbeddedEnvConfig(data_dir=str(tmp_path_factory.mktemp("embedded")), **SMALL))
    yield e
    e.close()


def box_env(budget=500, depth=False) -> EmbeddedEnvironment:
    """One empty 5 x 5 m room; the agent at x = 1 faces the west wall (x = 0)."""
    house = House("box", "r2r", 0, [Room(0, "kitchen", 0.0, 5.0, 0.0, 5.0)], [], [])
    ep = Episode("1", "box", "walk into the wall", [1.0, 0.0, 2.5], heading_to_quaternion(math.pi),
                 [[1.0, 0.0, 2.5], [4.0, 0.0, 2.5]], [{"position": [4.0, 0.0, 2.5], "radius": 3.0}], 1, 3.0)
    cfg = EmbeddedEnvConfig(width=64, height=48, move_budget=budget, depth=depth)
    return EmbeddedEnvironment(cfg, data=([ep], {}, {"box": house}))


def test_observation(env):
    ep_env = env.open(env.episodes()[0])
    obs = ep_env.reset()
    assert obs.rgb.shape == (48, 64, 3) and obs.rgb.dtype == np.uint8 and obs.depth is None
    assert obs.rgb.std() > 5  # something is drawn
    assert ep_env.turn_degrees == 15.0 and ep_env.forward_meters == 0.25 and ep_env.move_budget == 500
    assert ep_env.poses()[0].position == tuple(ep_env.episode.start_position)


def test_depth_and_collisions():
    e = box_env(depth=True)
    ep_env = e.open(e.episodes()[0])
    obs = ep_env.reset()
    assert obs.depth.shape == (48, 64) and 0.9 < float(obs.depth[24, 32]) < 1.1  # the wall is 1 m ahead
    obs, rec = ep_env.step([F, F, F, F, L])
    # x: 1.0 -> 0.75 -> 0.5, then blocked (radius 0.4): the 3rd and 4th FORWARD hit the wall
    assert rec.executed == [F, F, F, F, L] and rec.collisions == [2, 3]
    assert rec.moves_used == 5 and rec.moves_left == 495 and not rec.terminated
    assert ep_env.pose().position[0] == pytest.approx(0.5)
    assert "blocked by an obstacle on 2 forward step(s)" in rec.describe()
    e.close()


def test_budget_terminates_the_batch():
    e = box_env(budget=5)
    ep_env = e.open(e.episodes()[0])
    ep_env.reset()
    _, rec = ep_env.step([L, R, L])
    assert rec.moves_used == 3 and not rec.terminated
    _, rec = ep_env.step([L, L, L, L])
    assert rec.executed == [L, L] and rec.terminated and not rec.stopped and rec.moves_left == 0
    assert rec.reason == "movement budget exhausted"
    _, rec = ep_env.step([S])
    assert rec.executed == [] and rec.terminated and rec.reason == "the episode is over"
    assert len(ep_env.poses()) == 6 and ep_env.evaluate()["sr"] == 0.0  # timeout without STOP scores 0
    e.close()


def test_stop_semantics():
    e = box_env(budget=1)
    ep_env = e.open(e.episodes()[0])
    ep_env.reset()
    _, rec = ep_env.step([R, S, F, F])  # the last budgeted move ends the episode: the STOP never runs
    assert rec.executed == [R] and not rec.stopped and rec.terminated and rec.moves_used == 1
    assert rec.reason == "movement budget exhausted"
    e.close()
    e = box_env(budget=5)
    ep_env = e.open(e.episodes()[0])
    ep_env.reset()
    _, rec = ep_env.step([R, S, F, F])
    assert rec.executed == [R, S] and rec.stopped and rec.terminated and rec.moves_used == 1
    assert "primitives after STOP" in rec.reason
    e.close()
    e = box_env()
    ep_env = e.open(e.episodes()[0])
    ep_env.reset()
    _, rec = ep_env.step([S, F])
    assert rec.executed == [S] and rec.moves_used == 0 and rec.moves_left == 500
    assert len(ep_env.poses()) == 1
    m = ep_env.evaluate()
    assert m["steps"] == 1.0 and m["pl"] == 0.0
    assert m["ne"] == pytest.approx(3.0) and m["sr"] == 0.0 and m["osr"] == 0.0  # success needs NE < 3.0 (strict)
    e.close()


def test_ground_truth_replays_exactly(env):
    ids = {0: S, 1: F, 2: L, 3: R}
    for episode in env.episodes()[:2]:
        ep_env = env.open(episode)
        ep_env.reset()
        _, rec = ep_env.step([ids[a] for a in ep_env.gt["actions"]])
        assert rec.stopped and [list(p.position) for p in ep_env.poses()] == ep_env.gt["locations"]


def test_oracle_reaches_the_goal(env):
    for episode in env.episodes()[:2]:
        ep_env = env.open(episode)
        ep_env.reset()
        while not ep_env.step([ep_env.oracle_action()])[1].terminated:
            pass
        m = ep_env.evaluate()
        assert set(m) >= {"ne", "osr", "sr", "spl", "ndtw", "sdtw", "pl", "steps"}
        assert m["sr"] == 1.0 and m["spl"] >= 0.85 and m["ne"] < 0.5


def test_culled_rendering_matches_full_rendering(env):
    world = env.world
    rng = np.random.default_rng(0)
    for house in list(env.houses.values())[:2]:
        mask, (x0, z0) = house.free_mask(0.25)
        ii, jj = np.nonzero(mask)
        for k in rng.choice(len(ii), 12, replace=False):
            pose = ((x0 + (jj[k] + 0.5) * 0.25, z0 + (ii[k] + 0.5) * 0.25), float(rng.uniform(-math.pi, math.pi)))
            culled, _ = world.observe(house, *pose)
            world.cull = False
            full, _ = world.observe(house, *pose)
            world.cull = True
            # Identical but for antialiased edge pixels (what shows through sub-pixel cracks).
            diff = np.abs(culled.astype(int) - full.astype(int)).max(2)
            assert (diff > 2).mean() < 0.05 and diff.mean() < 2.0


def test_environments_do_not_share_scenes(env):
    other = EmbeddedEnvironment(EmbeddedEnvConfig(**{**SMALL, "seed": 6}, data_dir=env.root.as_posix() + "-b"))
    a, b = env.open(env.episodes()[0]), other.open(other.episodes()[0])
    first = a.reset().rgb
    b.reset()
    assert np.array_equal(a.reset().rgb, first)
    other.close()


def test_registry_and_yaml():
    for name, kind in (("embedded_r2r", "r2r"), ("embedded_rxr", "rxr")):
        cfg = registry.validate("env", OmegaConf.load(CONF / f"{name}.yaml"))
        assert isinstance(cfg, EmbeddedEnvConfig) and cfg.kind == kind and cfg.turn_degrees == 15
    with pytest.raises(registry.ConfigError):
        registry.validate("env", {"name": "embedded", "widht": 3})


def test_topdown_png(env, tmp_path):
    ep_env = env.open(env.episodes()[0])
    ep_env.reset()
    ep_env.step([F, F, L])
    png = render_topdown(ep_env, path=tmp_path / "map.png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and (tmp_path / "map.png").read_bytes() == png
    assert render_topdown(ep_env.house)[:4] == b"\x89PNG"


def test_package_import_is_light():
    import subprocess
    import sys

    code = "import sys, navharness.plugins.envs.embedded; print('pyglet' in sys.modules, 'miniworld' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]  # GL is imported only when the first frame renders
