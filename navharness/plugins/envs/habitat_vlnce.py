"""VLN-CE in habitat (env=r2r_ce, env=rxr_ce): R2R-CE and RxR-CE on Matterport3D scenes.

Written against habitat-lab 0.3.x: the simulator node of a composed habitat config
(`habitat.get_config`), `habitat.sims.make_sim`, `ShortestPathFollower` for the oracle, and
the `HabitatSim` calls `set_agent_state`, `get_observations_at`, `step`,
`previous_step_collided`, `get_agent_state`, `geodesic_distance`, `reconfigure`. We drive the
simulator directly instead of `habitat.Env` so the episode list, the RxR language filter
and the metrics stay ours (navharness.vlnce and navharness.metrics), identical to the
embedded benchmark.

habitat is imported only inside `factory` (and the `_HabitatAPI` it builds): importing this
module, listing its config and the tests all work without habitat-sim.
"""

from __future__ import annotations

import copy
import importlib
import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np
from omegaconf import open_dict, read_write

from navharness.metrics import vlnce_metrics
from navharness.env import MoveCounter, execute_batch
from navharness.registry import ConfigError, register
from navharness.types import Action, Episode, ExecutionRecord, Observation, Pose
from navharness.vlnce import load_episodes, load_ground_truth

# habitat-lab's HabitatSim agent action space (habitat_simulator.py, create_sim_config) and
# the default HabitatSimActions ids agree: 0 stop, 1 move_forward, 2 turn_left, 3 turn_right.
ACTION_NAMES = {
    Action.STOP: "stop",
    Action.FORWARD: "move_forward",
    Action.LEFT: "turn_left",
    Action.RIGHT: "turn_right",
}
ACTION_IDS = {Action.STOP: 0, Action.FORWARD: 1, Action.LEFT: 2, Action.RIGHT: 3}
ID_TO_ACTION = {v: k for k, v in ACTION_IDS.items()}

INSTALL_HINT = (
    "create a conda env with habitat-sim (conda install habitat-sim headless -c conda-forge -c aihabitat), "
    "then `pip install -e .[habitat]` in it (see docs/vlnce.md)"
)


@dataclass
class HabitatVLNCEConfig:
    name: str = "habitat_vlnce"
    benchmark: str = "r2r_ce"  # used in messages and results
    split: str = "val_unseen"
    # `{split}` and `{role}` (RxR-CE: guide / follower) are filled in.
    data_path: str = "data/datasets/R2R_VLNCE_v1-3_preprocessed/{split}/{split}.json.gz"
    # nDTW reference (VLN-CE uses the gt `locations`); null: the episode's reference_path.
    gt_path: Optional[str] = "data/datasets/R2R_VLNCE_v1-3_preprocessed/{split}/{split}_gt.json.gz"
    scenes_dir: str = "data/scene_datasets"
    role: str = "guide"
    language: Optional[str] = "en"  # "en" keeps en-US and en-IN; an exact code ("hi-IN"); null: all
    # A file with one episode id per line (# comments allowed), e.g. the Open-Nav 100 subset.
    episode_ids_file: Optional[str] = None
    # Action space: VLN-CE's R2R-CE uses 0.25 m / 15 deg and the official RxR-CE config 30 deg;
    # the paper uses 15 deg for both, so that is the default here.
    forward_meters: float = 0.25
    turn_degrees: float = 15.0
    move_budget: int = 500  # movement primitives (STOP costs none)
    success_distance: float = 3.0  # set explicitly: habitat-lab's Success default is 0.2
    oracle_goal_radius: float = 0.5  # where the shortest-path follower says STOP
    width: int = 640
    height: int = 480
    hfov: int = 90
    depth: bool = False
    sensor_height: float = 1.25  # camera above the agent base (habitat's default RGB position)
    agent_height: float = 1.5
    agent_radius: float = 0.1
    allow_sliding: bool = True  # R2R-CE slides along walls; RxR-CE does not
    gpu_device_id: int = 0
    habitat_config: str = "benchmark/nav/vln_r2r.yaml"  # only its simulator node is used


# --- pure helpers ----------------------------------------------------------------------------


def format_path(template: str, cfg: HabitatVLNCEConfig) -> Path:
    try:
        return Path(template.format(split=cfg.split, role=cfg.role)).expanduser()
    except (KeyError, IndexError, ValueError) as err:
        raise ConfigError(f"env={cfg.benchmark}: bad path template {template!r} ({err}); use {{split}} and {{role}}") from None


def scene_path(scenes_dir: Path, scene_id: str) -> Path:
    """VLN-CE scene ids are relative to data/scene_datasets/ (e.g. mp3d/X/X.glb)."""
    prefix = "data/scene_datasets/"
    if scene_id.startswith(prefix):
        scene_id = scene_id[len(prefix):]
    return scenes_dir / scene_id


def read_episode_ids(path: Path) -> list[str]:
    if not path.is_file():
        raise ConfigError(f"episode_ids_file not found: {path}")
    ids = []
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            ids.append(line)
    if not ids:
        raise ConfigError(f"episode_ids_file {path} lists no episode ids")
    return ids


def select_episodes(episodes: list[Episode], ids: Sequence[str], where: str) -> list[Episode]:
    """Keep the listed ids in the split's order; every listed id must exist (catches a wrong split)."""
    by_id = {e.episode_id: e for e in episodes}
    missing = [i for i in ids if i not in by_id]
    if missing:
        shown = ", ".join(missing[:5]) + (", ..." if len(missing) > 5 else "")
        raise ConfigError(f"episode_ids_file: {len(missing)} of {len(ids)} ids are not in {where}: {shown}")
    wanted = set(ids)
    return [e for e in episodes if e.episode_id in wanted]


def heading_from_rotation(rotation: Any) -> float:
    """Yaw (radians, counter-clockwise seen from above, 0 facing -z) of a quaternion.

    Accepts numpy-quaternion (habitat's AgentState.rotation, attributes x y z w) or a
    sequence [x, y, z, w] (the VLN-CE episode schema).
    """
    if hasattr(rotation, "w"):
        x, y, z, w = rotation.x, rotation.y, rotation.z, rotation.w
    else:
        x, y, z, w = rotation
    # The agent looks along -z; rotate that vector and measure its angle about +y.
    return math.atan2(2.0 * (x * z + w * y), 1.0 - 2.0 * (x * x + y * y))


def apply_sim_settings(sim_cfg: Any, cfg: HabitatVLNCEConfig) -> None:
    """Write our action space, sensors and agent size into habitat's simulator config node."""
    if not float(cfg.turn_degrees).is_integer():
        raise ConfigError(f"env={cfg.benchmark}: turn_degrees must be a whole number (habitat's turn_angle is an int)")
    with read_write(sim_cfg), open_dict(sim_cfg):
        sim_cfg.forward_step_size = float(cfg.forward_meters)
        sim_cfg.turn_angle = int(cfg.turn_degrees)
        sim_cfg.habitat_sim_v0.allow_sliding = cfg.allow_sliding
        sim_cfg.habitat_sim_v0.gpu_device_id = cfg.gpu_device_id
        order = list(sim_cfg.get("agents_order") or sim_cfg.agents.keys())
        agent = sim_cfg.agents[order[0]]
        agent.height = float(cfg.agent_height)
        agent.radius = float(cfg.agent_radius)
        sensors = agent.sim_sensors
        names = ["rgb_sensor"] + (["depth_sensor"] if cfg.depth else [])
        for name in names:
            if name not in sensors:
                raise ConfigError(f"env={cfg.benchmark}: habitat config {cfg.habitat_config} has no {name}")
            sensors[name].width = cfg.width
            sensors[name].height = cfg.height
            sensors[name].hfov = cfg.hfov
            sensors[name].position = [0.0, float(cfg.sensor_height), 0.0]
        if not cfg.depth and "depth_sensor" in sensors:
            del sensors["depth_sensor"]  # rendering depth nobody reads costs time


def scene_config(base: Any, scene: str) -> Any:
    cfg = copy.deepcopy(base)
    with read_write(cfg), open_dict(cfg):
        cfg.scene = scene
    return cfg


# --- the episode -----------------------------------------------------------------------------


class HabitatVLNCEEpisode:
    """One episode on a habitat simulator that the environment lends it until close()."""

    def __init__(
        self,
        episode: Episode,
        sim: Any,
        cfg: HabitatVLNCEConfig,
        reference: list[list[float]],
        follower: Callable[[], Any],
        release: Callable[[], None] = lambda: None,
    ):
        self.episode = episode
        self.turn_degrees = float(cfg.turn_degrees)
        self.forward_meters = float(cfg.forward_meters)
        self.move_budget = int(cfg.move_budget)
        self._sim = sim
        self._cfg = cfg
        self._reference = reference
        self._follower = follower
        self._release = release
        self._goals = [list(g["position"]) for g in episode.goals]
        self._positions: list[list[float]] = []
        self._distances: list[float] = []  # geodesic to the nearest goal, per position
        self._poses: list[Pose] = []
        self._obs: Observation | None = None
        self._counter = MoveCounter(self.move_budget)
        self._closed = False

    # the agent's view

    def reset(self) -> Observation:
        self._sim.reset()
        self._sim.set_agent_state(list(self.episode.start_position), list(self.episode.start_rotation))
        # get_observations_at also clears previous_step_collided (no step was taken)
        raw = self._sim.get_observations_at()
        self._positions, self._distances, self._poses = [], [], []
        self._counter = MoveCounter(self.move_budget)
        self._record_pose()
        self._obs = self._observation(raw)
        return self._obs

    def step(self, actions: Sequence[Action]) -> tuple[Observation, ExecutionRecord]:
        if self._obs is None:
            raise RuntimeError("step() before reset()")
        # VLN-CE ends an episode at 500 actions with STOP counted as one; ending right at the
        # last move (a later STOP is not executed) keeps that count.
        return self._obs, execute_batch(actions, self._counter, self._move)

    def _move(self, action: Action) -> bool:
        raw = self._sim.step(ACTION_IDS[action])
        self._record_pose()
        self._obs = self._observation(raw)
        return bool(self._sim.previous_step_collided)

    def pose(self) -> Pose:
        return self._poses[-1] if self._poses else self._current_pose()

    def poses(self) -> list[Pose]:
        return list(self._poses)

    def oracle_action(self) -> Action:
        """Next primitive towards the first goal (VLN-CE's shortest-path sensor also uses goals[0])."""
        action = self._follower().get_next_action(self._goals[0])
        if action is None:
            return Action.STOP
        return ID_TO_ACTION.get(int(action), Action.STOP)

    # the evaluator's view

    def evaluate(self) -> dict[str, float]:
        if not self._positions:
            raise RuntimeError("evaluate() before reset()")
        # distances were taken from the simulator as the agent moved, so this works after
        # close(), when the simulator may already serve another episode
        lookup = {tuple(p): d for p, d in zip(self._positions, self._distances)}
        return vlnce_metrics(
            self._positions,
            self._counter.stopped,
            lambda p: lookup[tuple(p)],
            self._reference,
            start_distance=self._distances[0],
            success_distance=self._cfg.success_distance,
        )

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._release()

    # internals

    def _current_pose(self) -> Pose:
        state = self._sim.get_agent_state()
        position = [float(v) for v in np.asarray(state.position).tolist()]
        return Pose(position=tuple(position), heading=heading_from_rotation(state.rotation))

    def _record_pose(self) -> None:
        pose = self._current_pose()
        position = list(pose.position)
        self._poses.append(pose)
        self._positions.append(position)
        self._distances.append(float(self._sim.geodesic_distance(position, self._goals)))

    @staticmethod
    def _observation(raw: dict) -> Observation:
        rgb = np.asarray(raw["rgb"])[..., :3].astype(np.uint8, copy=False)
        depth = raw.get("depth")
        if depth is not None:
            depth = np.asarray(depth, dtype=np.float32)
            depth = depth[..., 0] if depth.ndim == 3 else depth
        return Observation(rgb=rgb, depth=depth)


# --- the environment -------------------------------------------------------------------------


class _HabitatAPI:
    """The three habitat-lab entry points we use; the tests pass a stub with the same methods."""

    def __init__(self, habitat_config: str):
        self._habitat_config = habitat_config

    def base_sim_config(self) -> Any:
        import habitat

        return _outside_running_hydra(lambda: habitat.get_config(self._habitat_config)).habitat.simulator

    def make_sim(self, sim_cfg: Any) -> Any:
        from habitat.sims import make_sim

        return make_sim(id_sim=sim_cfg.type, config=sim_cfg)

    def make_follower(self, sim: Any, goal_radius: float) -> Any:
        from habitat.tasks.nav.shortest_path_follower import ShortestPathFollower

        return ShortestPathFollower(sim, goal_radius, return_one_hot=False)


def _outside_running_hydra(fn: Callable[[], Any]) -> Any:
    """Run `fn` (habitat.get_config) with Hydra's global state set aside.

    habitat.get_config calls hydra's initialize_config_dir, which refuses to run while a
    Hydra app (our CLI) is running and changes Hydra's version_base; both are restored.
    """
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.singleton import Singleton
    from hydra.version import VersionBase

    saved = Singleton._instances.pop(GlobalHydra, None)
    base = VersionBase.instance().version_base
    try:
        return fn()
    finally:
        Singleton._instances.pop(GlobalHydra, None)
        if saved is not None:
            Singleton._instances[GlobalHydra] = saved
        VersionBase.instance().version_base = base


class HabitatVLNCEEnvironment:
    """Episodes of one split; each open episode borrows a simulator from a small pool.

    One simulator per concurrently open episode (run.concurrency), reused across episodes
    and reconfigured only when the scene changes: a scene load takes seconds.
    """

    def __init__(self, cfg: HabitatVLNCEConfig, api: Any):
        self.cfg = cfg
        self._api = api
        where = f"env={cfg.benchmark}"
        data = format_path(cfg.data_path, cfg)
        if not data.is_file():
            raise ConfigError(f"{where}: episode file not found: {data} (data_path, split={cfg.split}; see docs/vlnce.md)")
        self._scenes_dir = Path(cfg.scenes_dir).expanduser()
        if not self._scenes_dir.is_dir():
            raise ConfigError(f"{where}: scenes_dir not found: {self._scenes_dir} (Matterport3D scenes for habitat; see docs/vlnce.md)")
        episodes = load_episodes(data, language=cfg.language)
        if cfg.episode_ids_file:
            ids = read_episode_ids(Path(cfg.episode_ids_file).expanduser())
            episodes = select_episodes(episodes, ids, f"{data.name} (split {cfg.split}, language {cfg.language})")
        self._gt: dict[str, dict] | None = None
        if cfg.gt_path:
            gt_file = format_path(cfg.gt_path, cfg)
            if not gt_file.is_file():
                raise ConfigError(f"{where}: ground-truth file not found: {gt_file} (gt_path; null uses reference_path for nDTW)")
            self._gt = load_ground_truth(gt_file)
            absent = [e.episode_id for e in episodes if e.episode_id not in self._gt]
            if absent:
                raise ConfigError(f"{where}: {gt_file} has no ground truth for {len(absent)} episodes, e.g. {absent[0]}")
        for e in episodes:
            if not scene_path(self._scenes_dir, e.scene_id).is_file():
                raise ConfigError(f"{where}: scene file not found: {scene_path(self._scenes_dir, e.scene_id)} (episode {e.episode_id})")
        self._episodes = episodes
        self._base: Any = None
        self._idle: list[Any] = []
        self._all: list[Any] = []
        self._followers: dict[int, Any] = {}
        self._lock = threading.Lock()

    def episodes(self) -> list[Episode]:
        return list(self._episodes)

    def reference(self, episode: Episode) -> list[list[float]]:
        if self._gt is not None:
            return self._gt[episode.episode_id]["locations"]
        return episode.reference_path

    def open(self, episode: Episode) -> HabitatVLNCEEpisode:
        scene = str(scene_path(self._scenes_dir, episode.scene_id))
        sim = self._acquire(scene)
        return HabitatVLNCEEpisode(
            episode,
            sim,
            self.cfg,
            self.reference(episode),
            follower=lambda: self._follower(sim),
            release=lambda: self._release(sim),
        )

    def close(self) -> None:
        with self._lock:
            sims, self._all, self._idle = self._all, [], []
            self._followers.clear()
        for sim in sims:
            sim.close()

    def _acquire(self, scene: str) -> Any:
        with self._lock:
            if self._base is None:
                self._base = self._api.base_sim_config()
                apply_sim_settings(self._base, self.cfg)
            same = [s for s in self._idle if s.habitat_config.scene == scene]
            sim = (same or self._idle or [None])[0]
            if sim is not None:
                self._idle.remove(sim)
        if sim is None:
            sim = self._api.make_sim(scene_config(self._base, scene))
            with self._lock:
                self._all.append(sim)
        elif sim.habitat_config.scene != scene:
            sim.reconfigure(scene_config(self._base, scene))
        return sim

    def _release(self, sim: Any) -> None:
        with self._lock:
            if sim in self._all and sim not in self._idle:
                self._idle.append(sim)

    def _follower(self, sim: Any) -> Any:
        # ShortestPathFollower rebuilds its greedy follower itself when the scene changes
        if id(sim) not in self._followers:
            self._followers[id(sim)] = self._api.make_follower(sim, self.cfg.oracle_goal_radius)
        return self._followers[id(sim)]


def require_habitat(benchmark: str) -> None:
    """Raise a one-line ConfigError unless habitat-sim and habitat-lab import."""
    for module, package in (("habitat_sim", "habitat-sim"), ("habitat", "habitat-lab")):
        try:
            importlib.import_module(module)
        except (ImportError, OSError) as err:  # OSError: a native library (EGL, CUDA) is missing
            reason = (str(err).splitlines() or [type(err).__name__])[0]
            raise ConfigError(f"env={benchmark} needs {package}, which does not import here ({reason}): {INSTALL_HINT}") from None


@register("env", "habitat_vlnce", config=HabitatVLNCEConfig)
def factory(cfg: HabitatVLNCEConfig, api: Any = None) -> HabitatVLNCEEnvironment:
    if api is None:
        require_habitat(cfg.benchmark)
        api = _HabitatAPI(cfg.habitat_config)
    return HabitatVLNCEEnvironment(cfg, api)
