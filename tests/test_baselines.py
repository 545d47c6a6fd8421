"""Model-free harnesses (oracle, random, forward) through the embedded env and navharness.metrics."""

import asyncio
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from navharness import registry
from navharness.harness import AsyncEpisodeEnv, EpisodeContext
from navharness.plugins.envs.embedded.environment import EmbeddedEnvConfig, EmbeddedEnvironment
from navharness.recorder import EpisodeRecorder
from navharness.types import Action

CONF = Path(__file__).resolve().parents[1] / "conf" / "harness"


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    cfg = EmbeddedEnvConfig(width=64, height=48, num_houses=2, episodes_per_house=2, seed=11,
                            data_dir=str(tmp_path_factory.mktemp("embedded")))
    e = EmbeddedEnvironment(cfg)
    yield e
    e.close()


def run(env, node, episode, seed=0):
    harness = registry.build("harness", node)
    ep_env = env.open(episode)
    ctx = EpisodeContext(episode, AsyncEpisodeEnv(ep_env, None), None, EpisodeRecorder(episode.episode_id, "t"),
                         max_interactions=60, seed=seed)
    result = asyncio.run(harness.run(ctx))
    return result, ep_env.evaluate(), ep_env.poses()


def test_configs_validate():
    for name in ("oracle", "random", "forward"):
        cfg = registry.validate("harness", OmegaConf.load(CONF / f"{name}.yaml"))
        assert type(cfg).__name__.lower().startswith(name)
    with pytest.raises(registry.ConfigError):
        registry.validate("harness", {"name": "random", "stop_probability": 0.1})


def test_oracle_succeeds(env):
    for episode in env.episodes()[:3]:
        result, m, _ = run(env, {"name": "oracle"}, episode)
        assert result.stopped and result.end_reason == "stop"
        assert m["sr"] == 1.0 and m["spl"] >= 0.85 and result.decisions == m["steps"]


def test_random_is_seeded(env):
    episode = env.episodes()[0]
    _, m1, p1 = run(env, {"name": "random"}, episode, seed=3)
    _, m2, p2 = run(env, {"name": "random"}, episode, seed=3)
    _, _, p3 = run(env, {"name": "random"}, episode, seed=4)
    assert p1 == p2 and m1 == m2 and p1 != p3
    result, m, poses = run(env, {"name": "random", "stop_prob": 1.0}, episode)
    assert result.stopped and len(poses) == 1 and m["steps"] == 1.0 and m["sr"] == 0.0


def test_forward_walks_then_stops(env):
    episode = env.episodes()[1]
    result, m, poses = run(env, {"name": "forward", "steps": 6, "stop_on_collision": False}, episode)
    assert result.stopped and result.decisions == 7 and len(poses) == 7
    assert m["pl"] <= 6 * 0.25 + 1e-9


def test_oracle_action_is_stop_once_over(env):
    ep_env = env.open(env.episodes()[0])
    ep_env.reset()
    ep_env.step([Action.STOP])
    assert ep_env.oracle_action() == Action.STOP
