"""The habitat VLN-CE environment without habitat: a stub simulator with HabitatSim's API."""

import math
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from navharness.plugins.envs import habitat_vlnce as hv
from navharness.registry import ConfigError, build, validate
from navharness.types import Action, Episode
from navharness.vlnce import write_episodes, write_ground_truth

F, L, R, S = Action.FORWARD, Action.LEFT, Action.RIGHT, Action.STOP
CONF = Path(__file__).resolve().parents[1] / "conf" / "env"


# --- a stub of habitat-lab's HabitatSim -------------------------------------------------------


class Quat:  # numpy-quaternion's attribute names
    def __init__(self, x, y, z, w):
        self.x, self.y, self.z, self.w = x, y, z, w


class StubSim:
    """Flat world: y is up, the agent faces -z at yaw 0; a wall at z = wall_z blocks FORWARD."""

    def __init__(self, sim_cfg, wall_z=None):
        self.habitat_config = sim_cfg
        self.wall_z = wall_z
        self.pos = np.zeros(3, dtype=np.float32)
        self.yaw = 0.0
        self.collided = False
        self.steps = []
        self.reconfigured = 0
        self.closed = False

    def _obs(self):
        # RGBA as habitat-sim renders it, tiny to keep the tests fast
        return {"rgb": np.full((3, 4, 4), len(self.steps), dtype=np.uint8), "depth": np.ones((3, 4, 1), np.float32)}

    def reset(self):
        self.collided = False
        return self._obs()

    def reconfigure(self, sim_cfg):
        self.habitat_config = sim_cfg
        self.reconfigured += 1

    def set_agent_state(self, position, rotation):
        self.pos = np.asarray(position, dtype=np.float32)
        self.yaw = hv.heading_from_rotation(rotation)
        return True

    def get_observations_at(self, position=None, rotation=None, keep_agent_at_new_pose=False):
        self.collided = False
        return self._obs()

    def step(self, action_id):
        self.steps.append(action_id)
        self.collided = False
        turn = math.radians(self.habitat_config.turn_angle)
        if action_id == 1:
            step = self.habitat_config.forward_step_size
            new = self.pos + np.array([-math.sin(self.yaw) * step, 0.0, -math.cos(self.yaw) * step], np.float32)
            if self.wall_z is not None and new[2] < self.wall_z:
                self.collided = True
            else:
                self.pos = new
        elif action_id == 2:
            self.yaw += turn
        elif action_id == 3:
            self.yaw -= turn
        return self._obs()

    @property
    def previous_step_collided(self):
        return self.collided

    def get_agent_state(self):
        return types.SimpleNamespace(position=self.pos.copy(), rotation=Quat(0.0, math.sin(self.yaw / 2), 0.0, math.cos(self.yaw / 2)))

    def geodesic_distance(self, a, goals):
        return min(math.dist(a, g) for g in goals)

    def close(self):
        self.closed = True


class StubFollower:
    def __init__(self, sim, radius, script):
        self.sim, self.radius, self.script = sim, radius, list(script)

    def get_next_action(self, goal):
        return self.script.pop(0)


def fake_sim_config():
    """The shape of habitat-lab 0.3's composed `habitat.simulator` node (benchmark/nav/vln_r2r.yaml)."""
    cfg = OmegaConf.create(
        {
            "type": "Sim-v0",
            "scene": "data/scene_datasets/habitat-test-scenes/van-gogh-room.glb",
            "forward_step_size": 0.25,
            "turn_angle": 10,
            "habitat_sim_v0": {"gpu_device_id": 0, "allow_sliding": True},
            "agents_order": ["main_agent"],
            "agents": {
                "main_agent": {
                    "height": 1.5,
                    "radius": 0.1,
                    "sim_sensors": {
                        "rgb_sensor": {"type": "HabitatSimRGBSensor", "width": 256, "height": 256, "hfov": 90, "position": [0, 1.25, 0]},
                        "depth_sensor": {"type": "HabitatSimDepthSensor", "width": 256, "height": 256, "hfov": 90, "position": [0, 1.25, 0]},
                    },
                }
            },
        }
    )
    OmegaConf.set_struct(cfg, True)
    OmegaConf.set_readonly(cfg, True)  # habitat.get_config returns a read-only config
    return cfg


class StubAPI:
    def __init__(self, wall_z=None, script=()):
        self.wall_z, self.script = wall_z, script
        self.sims, self.followers = [], []

    def base_sim_config(self):
        return fake_sim_config()

    def make_sim(self, sim_cfg):
        self.sims.append(StubSim(sim_cfg, self.wall_z))
        return self.sims[-1]

    def make_follower(self, sim, radius):
        self.followers.append(StubFollower(sim, radius, self.script))
        return self.followers[-1]


# --- fixtures in the VLN-CE schema ---------------------------------------------------------


def make_episode(eid, scene="S1", lang=None):
    info = {"instruction": {"language": lang}} if lang else {}
    return Episode(
        episode_id=str(eid),
        scene_id=f"mp3d/{scene}/{scene}.glb",
        instruction=f"walk ahead ({eid})",
        start_position=[0.0, 0.0, 0.0],
        start_rotation=[0.0, 0.0, 0.0, 1.0],  # facing -z
        reference_path=[[0.0, 0.0, 0.0], [0.0, 0.0, -9.0]],  # sparse; nDTW must not use it
        goals=[{"position": [0.0, 0.0, -1.0], "radius": 3.0}],
        trajectory_id=eid,
        geodesic_distance=1.0,
        info=info,
    )


@pytest.fixture
def data(tmp_path):
    root = tmp_path / "data"
    split = root / "datasets" / "R2R" / "val_unseen"
    write_episodes(split / "val_unseen.json.gz", [make_episode(1), make_episode(2), make_episode(3, "S2")])
    line = [[0.0, 0.0, -0.25 * i] for i in range(5)]
    write_ground_truth(split / "val_unseen_gt.json.gz", {k: {"locations": line, "actions": [1] * 4 + [0], "forward_steps": 4} for k in "123"})
    for scene in ("S1", "S2"):
        glb = root / "scene_datasets" / "mp3d" / scene / f"{scene}.glb"
        glb.parent.mkdir(parents=True)
        glb.write_bytes(b"")
    return root


def make_cfg(data, **kw):
    fields = dict(
        data_path=str(data / "datasets/R2R/{split}/{split}.json.gz"),
        gt_path=str(data / "datasets/R2R/{split}/{split}_gt.json.gz"),
        scenes_dir=str(data / "scene_datasets"),
        width=4,
        height=3,
    )
    fields.update(kw)
    return hv.HabitatVLNCEConfig(**fields)


def open_episode(data, api=None, index=0, **kw):
    api = api or StubAPI()
    env = hv.factory(make_cfg(data, **kw), api=api)
    ep = env.open(env.episodes()[index])
    ep.reset()
    return env, ep, api


# --- action mapping --------------------------------------------------------------------------


def test_habitat_action_mapping_matches_habitat_lab():
    # habitat-lab HabitatSim's agent action space and HabitatSimActions
    assert hv.ACTION_IDS == {S: 0, F: 1, L: 2, R: 3}
    assert hv.ACTION_NAMES == {S: "stop", F: "move_forward", L: "turn_left", R: "turn_right"}
    assert set(hv.ACTION_IDS) == set(Action)
    assert all(hv.ID_TO_ACTION[i] is a for a, i in hv.ACTION_IDS.items())


# --- batch, budget, STOP ---------------------------------------------------------------------


def test_habitat_vlnce_batch_runs_in_order(data):
    env, ep, api = open_episode(data)
    obs, rec = ep.step([F, L, F, R])
    assert api.sims[0].steps == [1, 2, 1, 3]
    assert rec.executed == [F, L, F, R] and rec.requested == [F, L, F, R]
    assert rec.moves_used == 4 and rec.moves_left == 496
    assert not rec.stopped and not rec.terminated and rec.reason == ""
    assert len(ep.poses()) == 5
    assert ep.poses()[2].heading == pytest.approx(math.radians(15))
    assert obs.rgb.shape == (3, 4, 3) and obs.rgb.dtype == np.uint8  # alpha dropped
    assert obs.depth.shape == (3, 4)


def test_habitat_vlnce_turns_and_steps_use_config(data):
    env, ep, api = open_episode(data, turn_degrees=30, forward_meters=0.5)
    assert ep.turn_degrees == 30.0 and ep.forward_meters == 0.5 and ep.move_budget == 500
    sim_cfg = api.sims[0].habitat_config
    assert sim_cfg.turn_angle == 30 and sim_cfg.forward_step_size == 0.5
    ep.step([F])
    assert ep.pose().position == pytest.approx((0.0, 0.0, -0.5))


def test_habitat_vlnce_stop_ends_the_batch_and_costs_nothing(data):
    env, ep, api = open_episode(data)
    _, rec = ep.step([F, S, F])
    assert rec.executed == [F, S]
    assert api.sims[0].steps == [1]  # STOP is never sent to the simulator
    assert rec.stopped and rec.terminated and "stopped" in rec.reason
    assert rec.moves_used == 1 and rec.moves_left == 499
    _, again = ep.step([F])
    assert again.executed == [] and again.terminated and "the episode is over" in again.reason
    assert api.sims[0].steps == [1]


def test_habitat_vlnce_budget_within_and_across_batches(data):
    env, ep, api = open_episode(data, move_budget=5)
    _, first = ep.step([L, L, L])
    assert first.moves_left == 2 and not first.terminated
    _, second = ep.step([R, R, R, S])
    assert second.executed == [R, R]  # the budget ends the episode before the STOP
    assert second.terminated and not second.stopped and "movement budget exhausted" in second.reason
    assert second.moves_used == 5 and second.moves_left == 0
    assert ep.evaluate()["sr"] == 0.0


def test_habitat_vlnce_budget_exhausted_in_one_batch(data):
    env, ep, api = open_episode(data, move_budget=3)
    _, rec = ep.step([L] * 10)
    assert rec.executed == [L, L, L] and rec.terminated and len(api.sims[0].steps) == 3


def test_habitat_vlnce_collisions_are_blocked_forward_indices(data):
    env, ep, api = open_episode(data, api=StubAPI(wall_z=-0.3))
    _, rec = ep.step([F, F, L, R, F])
    assert rec.executed == [F, F, L, R, F]
    assert rec.collisions == [1, 4]  # the second and last FORWARD hit the wall; turns never count
    assert ep.pose().position == pytest.approx((0.0, 0.0, -0.25))
    assert "blocked by an obstacle on 2" in rec.describe()


def test_habitat_vlnce_step_before_reset(data):
    env = hv.factory(make_cfg(data), api=StubAPI())
    with pytest.raises(RuntimeError):
        env.open(env.episodes()[0]).step([F])


# --- metrics wiring --------------------------------------------------------------------------


def test_habitat_vlnce_metrics_use_sim_geodesic_and_gt_locations(data):
    env, ep, api = open_episode(data)
    ep.step([F, F, F, F, S])
    m = ep.evaluate()
    # goal at z = -1, the agent ends there: NE 0, success, path 1 m with d0 = 1
    assert m["ne"] == pytest.approx(0.0, abs=1e-6)
    assert m["sr"] == 1.0 and m["osr"] == 1.0
    assert m["pl"] == pytest.approx(1.0) and m["spl"] == pytest.approx(1.0)
    # the gt locations equal the walked path; the sparse reference_path would give nDTW < 1
    assert env.reference(ep.episode)[-1] == [0.0, 0.0, -1.0]
    assert m["ndtw"] == pytest.approx(1.0) and m["sdtw"] == pytest.approx(1.0)
    assert m["steps"] == 5.0


def test_habitat_vlnce_metrics_survive_close_and_sim_reuse(data):
    env, ep, api = open_episode(data)
    ep.step([F, F, S])
    before = ep.evaluate()
    ep.close()
    nxt = env.open(env.episodes()[1])
    nxt.reset()
    nxt.step([L, L, F])  # the same simulator, moved elsewhere
    assert api.sims == [nxt._sim]
    assert ep.evaluate() == before
    assert before["ne"] == pytest.approx(0.5) and before["sr"] == 1.0


def test_habitat_vlnce_success_distance_applies(data):
    env, ep, api = open_episode(data, success_distance=0.2)
    ep.step([F, F, S])  # 0.5 m short of the goal
    assert ep.evaluate()["sr"] == 0.0


def test_habitat_vlnce_reference_path_without_gt(data):
    env, ep, api = open_episode(data, gt_path=None)
    assert env.reference(ep.episode) == ep.episode.reference_path
    ep.step([S])
    assert ep.evaluate()["ndtw"] < 1.0


# --- oracle ----------------------------------------------------------------------------------


def test_habitat_vlnce_oracle_action_maps_follower_ids(data):
    api = StubAPI(script=[1, 2, 3, 0, None])
    env, ep, _ = open_episode(data, api=api, oracle_goal_radius=0.75)
    assert [ep.oracle_action() for _ in range(5)] == [F, L, R, S, S]
    assert len(api.followers) == 1 and api.followers[0].radius == 0.75
    assert api.followers[0].sim is api.sims[0]


# --- simulator pool and scenes ---------------------------------------------------------------


def test_habitat_vlnce_one_simulator_per_open_episode(data):
    api = StubAPI()
    env = hv.factory(make_cfg(data), api=api)
    e1, e2, e3 = env.episodes()
    a, b = env.open(e1), env.open(e2)
    assert len(api.sims) == 2 and a._sim is not b._sim
    assert a._sim.habitat_config.scene.endswith("mp3d/S1/S1.glb")
    a.close()
    a.close()  # idempotent
    c = env.open(e3)  # another scene: reuse the idle simulator, reconfigured
    assert c._sim is a._sim and c._sim.reconfigured == 1
    assert c._sim.habitat_config.scene.endswith("mp3d/S2/S2.glb")
    b.close()
    d = env.open(e1)  # the idle simulator already on S1 is preferred
    assert d._sim is b._sim and b._sim.reconfigured == 0
    env.close()
    assert all(s.closed for s in api.sims)


def test_habitat_vlnce_scene_path_strips_vlnce_prefix():
    root = Path("/scenes")
    assert hv.scene_path(root, "mp3d/X/X.glb") == Path("/scenes/mp3d/X/X.glb")
    assert hv.scene_path(root, "data/scene_datasets/mp3d/X/X.glb") == Path("/scenes/mp3d/X/X.glb")


# --- habitat config --------------------------------------------------------------------------


def test_habitat_sim_settings_written_into_readonly_config(data):
    sim_cfg = fake_sim_config()
    hv.apply_sim_settings(sim_cfg, make_cfg(data, width=640, height=480, hfov=79, sensor_height=0.88, agent_radius=0.18, allow_sliding=False))
    agent = sim_cfg.agents.main_agent
    rgb = agent.sim_sensors.rgb_sensor
    assert (rgb.width, rgb.height, rgb.hfov, list(rgb.position)) == (640, 480, 79, [0.0, 0.88, 0.0])
    assert "depth_sensor" not in agent.sim_sensors
    assert agent.radius == 0.18 and sim_cfg.habitat_sim_v0.allow_sliding is False
    assert sim_cfg.turn_angle == 15 and sim_cfg.forward_step_size == 0.25
    per_scene = hv.scene_config(sim_cfg, "/s/mp3d/X/X.glb")
    assert per_scene.scene == "/s/mp3d/X/X.glb" and sim_cfg.scene != per_scene.scene


def test_habitat_sim_settings_keep_depth_when_asked(data):
    sim_cfg = fake_sim_config()
    hv.apply_sim_settings(sim_cfg, make_cfg(data, depth=True))
    assert sim_cfg.agents.main_agent.sim_sensors.depth_sensor.width == 4


def test_habitat_turn_angle_must_be_whole(data):
    with pytest.raises(ConfigError, match="whole number"):
        hv.apply_sim_settings(fake_sim_config(), make_cfg(data, turn_degrees=12.5))


def test_habitat_heading_from_rotation():
    assert hv.heading_from_rotation([0, 0, 0, 1]) == pytest.approx(0.0)
    half = math.radians(90) / 2
    assert hv.heading_from_rotation([0, math.sin(half), 0, math.cos(half)]) == pytest.approx(math.pi / 2)
    assert hv.heading_from_rotation(Quat(0, math.sin(-half), 0, math.cos(-half))) == pytest.approx(-math.pi / 2)


def test_habitat_get_config_runs_inside_a_hydra_app(tmp_path):
    """habitat.get_config initialises Hydra itself, which fails inside our Hydra CLI unless set aside."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.version import VersionBase

    (tmp_path / "outer").mkdir()
    (tmp_path / "outer" / "app.yaml").write_text("a: 1\n")
    (tmp_path / "inner").mkdir()
    (tmp_path / "inner" / "hab.yaml").write_text("habitat: {simulator: {type: Sim-v0}}\n")

    def fake_get_config():  # what habitat.get_config does
        with initialize_config_dir(version_base=None, config_dir=str(tmp_path / "inner")):
            return compose(config_name="hab")

    with initialize_config_dir(version_base="1.3", config_dir=str(tmp_path / "outer")):
        outer = GlobalHydra.instance()
        base = VersionBase.instance().getbase()
        with pytest.raises(ValueError):
            fake_get_config()  # the failure being worked around
        assert hv._outside_running_hydra(fake_get_config).habitat.simulator.type == "Sim-v0"
        assert GlobalHydra.instance() is outer and GlobalHydra.instance().is_initialized()
        assert VersionBase.instance().getbase() == base
        assert compose(config_name="app").a == 1


# --- missing habitat -------------------------------------------------------------------------


def test_habitat_missing_sim_is_a_one_line_config_error(data, monkeypatch):
    monkeypatch.setitem(sys.modules, "habitat_sim", None)  # import fails as when not installed
    with pytest.raises(ConfigError) as err:
        build("env", {"name": "habitat_vlnce", "benchmark": "r2r_ce"})
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith("env=r2r_ce needs habitat-sim")
    assert "conda" in msg and "pip install -e .[habitat]" in msg


def test_habitat_missing_lab_is_named(monkeypatch):
    monkeypatch.setitem(sys.modules, "habitat_sim", types.ModuleType("habitat_sim"))
    monkeypatch.setitem(sys.modules, "habitat", None)
    with pytest.raises(ConfigError, match="env=rxr_ce needs habitat-lab"):
        hv.require_habitat("rxr_ce")


# --- data paths ------------------------------------------------------------------------------


def config_error(data, **kw):
    with pytest.raises(ConfigError) as err:
        hv.factory(make_cfg(data, **kw), api=StubAPI())
    assert "\n" not in str(err.value)
    return str(err.value)


def test_habitat_vlnce_data_path_errors(data):
    assert "episode file not found" in config_error(data, split="val_seen")
    assert "scenes_dir not found" in config_error(data, scenes_dir=str(data / "nope"))
    assert "ground-truth file not found" in config_error(data, gt_path=str(data / "gt_{split}.json.gz"))
    assert "bad path template" in config_error(data, data_path=str(data / "{splt}.json.gz"))


def test_habitat_vlnce_missing_scene_file(data):
    (data / "scene_datasets" / "mp3d" / "S2" / "S2.glb").unlink()
    assert "scene file not found" in config_error(data) and "episode 3" in config_error(data)


def test_habitat_vlnce_gt_must_cover_episodes(data):
    write_ground_truth(data / "datasets/R2R/val_unseen/val_unseen_gt.json.gz", {"1": {"locations": [[0.0, 0.0, 0.0]]}})
    assert "no ground truth for 2 episodes" in config_error(data)


# --- episode subset --------------------------------------------------------------------------


def test_habitat_vlnce_episode_ids_file_selects_subset(data, tmp_path):
    ids = tmp_path / "open_nav_ids.txt"
    ids.write_text("# subset\n3\n\n1  # first\n")
    env = hv.factory(make_cfg(data, episode_ids_file=str(ids)), api=StubAPI())
    assert [e.episode_id for e in env.episodes()] == ["1", "3"]  # the split's order


def test_habitat_vlnce_episode_ids_file_errors(data, tmp_path):
    assert "episode_ids_file not found" in config_error(data, episode_ids_file=str(tmp_path / "none.txt"))
    empty = tmp_path / "empty.txt"
    empty.write_text("# nothing\n")
    assert "lists no episode ids" in config_error(data, episode_ids_file=str(empty))
    wrong = tmp_path / "wrong.txt"
    wrong.write_text("1\n77\n78\n")
    msg = config_error(data, episode_ids_file=str(wrong))
    assert "2 of 3 ids are not in val_unseen.json.gz" in msg and "77, 78" in msg


def test_habitat_vlnce_rxr_role_and_language(tmp_path):
    root = tmp_path / "data"
    split = root / "datasets" / "RxR" / "val_unseen"
    eps = [make_episode(i, lang=lang) for i, lang in enumerate(["en-US", "hi-IN", "en-IN", "te-IN"])]
    write_episodes(split / "val_unseen_guide.json.gz", eps)
    glb = root / "scene_datasets" / "mp3d" / "S1" / "S1.glb"
    glb.parent.mkdir(parents=True)
    glb.write_bytes(b"")
    cfg = dict(
        data_path=str(root / "datasets/RxR/{split}/{split}_{role}.json.gz"),
        gt_path=None,
        scenes_dir=str(root / "scene_datasets"),
    )
    env = hv.factory(hv.HabitatVLNCEConfig(**cfg), api=StubAPI())  # language "en" by default
    assert [e.episode_id for e in env.episodes()] == ["0", "2"]
    env = hv.factory(hv.HabitatVLNCEConfig(**cfg, language="hi-IN"), api=StubAPI())
    assert [e.episode_id for e in env.episodes()] == ["1"]
    with pytest.raises(ConfigError, match="episode file not found"):
        hv.factory(hv.HabitatVLNCEConfig(**cfg, role="follower"), api=StubAPI())


# --- shipped configs -------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["r2r_ce", "rxr_ce"])
def test_habitat_vlnce_conf_files_validate(name):
    cfg = validate("env", OmegaConf.load(CONF / f"{name}.yaml"))
    assert isinstance(cfg, hv.HabitatVLNCEConfig)
    assert cfg.benchmark == name
    assert cfg.turn_degrees == 15 and cfg.forward_meters == 0.25 and cfg.success_distance == 3.0
    assert (cfg.width, cfg.height, cfg.move_budget, cfg.language) == (640, 480, 500, "en")
    assert "{split}" in cfg.data_path and cfg.gt_path.endswith("_gt.json.gz")
