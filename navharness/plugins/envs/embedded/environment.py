"""env=embedded: the Environment and EpisodeEnv of the embedded benchmark (see navharness/env.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

from navharness.metrics import vlnce_metrics
from navharness.plugins.envs.embedded.episodes import PATH_RANGE, SPLIT_HOUSES, GenerationParams, ensure_split, load_split
from navharness.plugins.envs.embedded.geodesic import Geodesic, GoalField
from navharness.plugins.envs.embedded.house import House
from navharness.plugins.envs.embedded.oracle import STOP_DISTANCE, oracle_action, quaternion_to_heading
from navharness.env import MoveCounter, execute_batch
from navharness.registry import ConfigError, register
from navharness.types import Action, Episode, ExecutionRecord, Observation, Pose


@dataclass
class EmbeddedEnvConfig:
    name: str = "embedded"
    kind: str = "r2r"  # r2r: 6-12 m paths, short instructions; rxr: 15-25 m, detailed
    split: str = "val_unseen"  # train | val_seen (seen houses) | val_unseen | test (unseen houses)
    num_houses: int = 10
    episodes_per_house: int = 10
    seed: int = 0
    width: int = 640
    height: int = 480
    hfov: float = 90.0  # horizontal field of view, degrees (VLN-CE's R2R-CE sensor)
    depth: bool = False
    turn_degrees: float = 15.0
    forward_meters: float = 0.25
    move_budget: int = 500  # movement primitives per episode; STOP costs none
    success_distance: float = 3.0
    data_dir: Optional[str] = None  # a split there is used as is; default: the cache (see episodes.py)


@register("env", "embedded", config=EmbeddedEnvConfig)
def make_embedded(cfg: EmbeddedEnvConfig) -> "EmbeddedEnvironment":
    return EmbeddedEnvironment(cfg)


class EmbeddedEnvironment:
    """Episodes of one split; one shared MiniWorld renderer for every open episode.

    `data` = (episodes, ground truth, houses by id) replaces the split on disk (tests, custom houses).
    """

    def __init__(self, cfg: EmbeddedEnvConfig, data: tuple[list[Episode], dict, dict[str, House]] | None = None):
        if cfg.kind not in PATH_RANGE:
            raise ConfigError(f"env.kind: {cfg.kind!r} is not one of {', '.join(PATH_RANGE)}")
        if cfg.split not in SPLIT_HOUSES:
            raise ConfigError(f"env.split: {cfg.split!r} is not one of {', '.join(SPLIT_HOUSES)}")
        if cfg.move_budget < 0 or cfg.forward_meters <= 0 or cfg.turn_degrees <= 0:
            raise ConfigError("env: move_budget must be >= 0, forward_meters and turn_degrees > 0")
        self.cfg = cfg
        self.params = GenerationParams(cfg.kind, cfg.seed, cfg.num_houses, cfg.episodes_per_house,
                                       cfg.forward_meters, cfg.turn_degrees, cfg.success_distance)
        if data is None:
            self.root = ensure_split(self.params, cfg.split, cfg.data_dir)
            data = load_split(self.root, cfg.split)
        self._episodes, self._gt, self.houses = data
        self._geodesics: dict[str, Geodesic] = {}
        self._world = None

    def episodes(self) -> list[Episode]:
        return list(self._episodes)

    def geodesic(self, house: House) -> Geodesic:
        if house.house_id not in self._geodesics:
            self._geodesics[house.house_id] = Geodesic(house)
        return self._geodesics[house.house_id]

    def warm_up(self, episodes: Sequence[Episode] = ()) -> None:
        """Create the renderer and compile the houses of `episodes` before the first episode runs."""
        from navharness.plugins.envs.embedded.world import GL_LOCK

        with GL_LOCK:
            for house_id in dict.fromkeys(e.scene_id for e in episodes):
                if house_id in self.houses:
                    self.world.activate(self.houses[house_id])
            _ = self.world

    @property
    def world(self):
        if self._world is None:
            from navharness.plugins.envs.embedded.world import HouseWorld  # imports pyglet/GL only now

            c = self.cfg
            self._world = HouseWorld(c.width, c.height, c.forward_meters, c.turn_degrees, c.hfov)
        return self._world

    def open(self, episode: Episode) -> "EmbeddedEpisodeEnv":
        house = self.houses.get(episode.scene_id)
        if house is None:
            raise ConfigError(f"episode {episode.episode_id}: scene {episode.scene_id!r} is not a house of this split")
        field = self.geodesic(house).field([g["position"] for g in episode.goals])
        return EmbeddedEpisodeEnv(self, episode, house, field, self._gt.get(str(episode.episode_id)))

    def close(self) -> None:
        if self._world is not None:
            self._world.close()
            self._world = None


class EmbeddedEpisodeEnv:
    """One episode: its own pose and budget; rendering through the environment's shared world."""

    def __init__(self, owner: EmbeddedEnvironment, episode: Episode, house: House, field: GoalField, gt: dict | None):
        self._owner = owner
        self.episode = episode
        self.house = house
        self.field = field
        self.gt = gt
        cfg = owner.cfg
        self.turn_degrees = float(cfg.turn_degrees)
        self.forward_meters = float(cfg.forward_meters)
        self.move_budget = int(cfg.move_budget)
        self._depth = cfg.depth
        self._success = cfg.success_distance
        self.reset_state()

    def reset_state(self) -> None:
        self._x, _, self._z = (float(v) for v in self.episode.start_position)
        self._heading = quaternion_to_heading(self.episode.start_rotation)
        self._poses = [self.pose()]
        self._counter = MoveCounter(self.move_budget)
        self._collisions = 0

    # -- agent side ---------------------------------------------------------------------------
    def reset(self) -> Observation:
        self.reset_state()
        return self._observe()

    def step(self, actions: Sequence[Action | str]) -> tuple[Observation, ExecutionRecord]:
        record = execute_batch(actions, self._counter, self._move)
        self._collisions += len(record.collisions)
        return self._observe(), record  # one render per batch: intermediate poses need no image

    def _move(self, action: Action) -> bool:
        (self._x, self._z), self._heading, blocked = self._owner.world.act(self.house, (self._x, self._z), self._heading, action)
        self._poses.append(self.pose())
        return blocked

    def _observe(self) -> Observation:
        rgb, depth = self._owner.world.observe(self.house, (self._x, self._z), self._heading, self._depth)
        return Observation(rgb=rgb, depth=depth)

    # -- evaluator / baselines side -----------------------------------------------------------
    def pose(self) -> Pose:
        heading = math.atan2(math.sin(self._heading), math.cos(self._heading))
        return Pose(position=(self._x, 0.0, self._z), heading=heading)

    def poses(self) -> list[Pose]:
        return list(self._poses)

    def oracle_action(self) -> Action:
        """Next primitive on the geodesic shortest path; STOP within 0.5 m of the goal."""
        if self._counter.terminated:
            return Action.STOP
        return oracle_action(self.house, self.field, self._x, self._z, self._heading, self.forward_meters,
                             self.turn_degrees, STOP_DISTANCE)

    def distance_to_goal(self, position: Sequence[float] | None = None) -> float:
        return self.field.distance(position if position is not None else (self._x, 0.0, self._z))

    def evaluate(self) -> dict[str, float]:
        positions = [list(p.position) for p in self._poses]
        reference = self.gt["locations"] if self.gt else self.episode.reference_path
        metrics = vlnce_metrics(positions, self._counter.stopped, self.field.distance, reference,
                                success_distance=self._success)
        metrics["collisions"] = float(self._collisions)
        return metrics

    def close(self) -> None:
        pass  # the world belongs to the Environment
