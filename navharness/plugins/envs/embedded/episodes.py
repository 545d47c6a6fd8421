"""Episode generation in the VLN-CE format, and the on-disk cache.

A split directory holds ``{split}.json.gz`` (episodes), ``{split}_gt.json.gz`` (the oracle's
actions and locations, VLN-CE's nDTW reference) and ``houses.json.gz`` (the house geometry the
episodes refer to by ``scene_id``). Everything is a deterministic function of
`GenerationParams`; the default cache directory is keyed by a hash of them, and a split is
written to a temporary directory first and renamed into place, so readers never see half a split.

Splits: ``train`` and ``val_seen`` share the "seen" houses (different episodes), ``val_unseen``
and ``test`` use "unseen" houses that no seen split contains.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import math
import os
import shutil
import tempfile
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from navharness import vlnce
from navharness.plugins.envs.embedded.geodesic import Geodesic, path_length
from navharness.plugins.envs.embedded.house import AGENT_RADIUS, House, generate_house
from navharness.plugins.envs.embedded.instructions import WORD_RANGES, generate as generate_instruction
from navharness.plugins.envs.embedded.oracle import STOP_DISTANCE, heading_to_quaternion, rollout, stored_heading
from navharness.registry import ConfigError
from navharness.types import Episode

GENERATOR_VERSION = 3  # bump when generation changes: it is part of the cache key
SPLIT_HOUSES = {"train": "seen", "val_seen": "seen", "val_unseen": "unseen", "test": "unseen"}
PATH_RANGE = {"r2r": (6.0, 12.0), "rxr": (15.0, 25.0)}  # geodesic start-goal distance, metres
ROOM_RANGE = {"r2r": (2, 4), "rxr": (3, 7)}  # rooms on the path, start and goal rooms included
VIEWPOINT_SPACING = 2.0  # reference_path points are at most this far apart (like R2R viewpoints)


@dataclass(frozen=True)
class GenerationParams:
    kind: str = "r2r"
    seed: int = 0
    num_houses: int = 10
    episodes_per_house: int = 10
    forward_meters: float = 0.25
    turn_degrees: float = 15.0
    success_distance: float = 3.0
    version: int = GENERATOR_VERSION

    def key(self) -> str:
        blob = json.dumps(asdict(self), sort_keys=True).encode()
        return f"{self.kind}-{hashlib.sha1(blob).hexdigest()[:12]}"


def _code(text: str) -> int:
    return zlib.crc32(text.encode())  # stable across processes, unlike hash()


def house_seed(params: GenerationParams, group: str, index: int) -> int:
    return int(np.random.SeedSequence([params.seed, _code(params.kind), _code(group), index]).generate_state(1)[0])


def houses_for(params: GenerationParams, split: str) -> list[House]:
    group = SPLIT_HOUSES[split]
    return [generate_house(f"{params.kind}-{group}-{i:03d}", params.kind, house_seed(params, group, i))
            for i in range(params.num_houses)]


# -- one episode -----------------------------------------------------------------------------

def _free_points(house: House, clearance: float, rng: np.random.Generator) -> np.ndarray:
    """Shuffled centres of 0.1 m cells where the agent has `clearance` to spare."""
    mask, (x0, z0) = house.free_mask(0.1, AGENT_RADIUS + clearance)
    ii, jj = np.nonzero(mask)
    pts = np.stack([x0 + (jj + 0.5) * 0.1, z0 + (ii + 0.5) * 0.1], 1).round(3)
    return pts[rng.permutation(len(pts))]


def _goal_candidates(house: House, rng: np.random.Generator) -> list[tuple[float, float]]:
    """Goals next to a landmark (mostly) or in the middle of a room, in random order."""
    out = []
    for lm in rng.permutation(len(house.landmarks)):
        lm = house.landmarks[int(lm)]
        for _ in range(12):
            a = rng.uniform(-math.pi, math.pi)
            r = lm.radius + AGENT_RADIUS + rng.uniform(0.2, 0.5)
            x, z = round(lm.x + math.cos(a) * r, 3), round(lm.z + math.sin(a) * r, 3)
            if house.room_at(x, z) == lm.room and house.clearance(x, z) >= AGENT_RADIUS + 0.1:
                out.append((x, z))
                break
    n_lm = len(out)
    for room in house.rooms:
        if room.type == "hallway":
            continue  # "the middle of the hallway" is too vague for a long corridor
        cx, cz = room.centre
        x, z = round(cx + rng.uniform(-0.3, 0.3), 3), round(cz + rng.uniform(-0.3, 0.3), 3)
        if house.clearance(x, z) >= AGENT_RADIUS + 0.1:
            out.append((x, z))
    order = rng.permutation(len(out))
    # Landmark goals come first twice as often as room centres.
    weights = np.array([2.0 if i < n_lm else 1.0 for i in order])
    order = order[np.argsort(-weights * rng.random(len(order)), kind="stable")]
    return [out[int(i)] for i in order]


def reference_points(path: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The geodesic polyline as R2R-like viewpoints: bends kept (clusters around one jamb merged),
    long straight stretches split so that no two points are more than VIEWPOINT_SPACING apart."""
    merged = [path[0]]
    for p in path[1:-1]:
        if math.dist(p, merged[-1]) >= 0.5:
            merged.append(p)
    if len(merged) > 1 and math.dist(merged[-1], path[-1]) < 0.5:
        merged.pop()
    merged.append(path[-1])
    out = [merged[0]]
    for a, b in zip(merged, merged[1:]):
        n = max(1, math.ceil(math.dist(a, b) / VIEWPOINT_SPACING))
        out += [(a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n) for k in range(1, n + 1)]
    return [(round(x, 4), round(z, 4)) for x, z in out]


def sample_episode(house: House, geo: Geodesic, params: GenerationParams, rng: np.random.Generator,
                   episode_id: str, budget: int = 500) -> tuple[Episode, dict] | None:
    lo, hi = PATH_RANGE[params.kind]
    rmin, rmax = ROOM_RANGE[params.kind]
    wlo, whi = WORD_RANGES[params.kind]
    starts = _free_points(house, 0.15, rng)
    fallback = None
    for goal in _goal_candidates(house, rng)[:12]:
        field = geo.field([goal])
        goal_room = house.room_at(*goal)
        tried = 0
        cand = starts[:400]
        bound = field.lower_bound(cand)
        for (x, z), b in zip(cand, bound):
            if not lo <= b <= hi or house.room_at(x, z) == goal_room:
                continue  # the bound is almost always the distance itself; it is never more
            d = field.distance((x, z))
            if not lo <= d <= hi:
                continue
            tried += 1
            if tried > 6:
                break
            path = field.path((x, z))
            heading = stored_heading(float(rng.uniform(-math.pi, math.pi)))
            gt = rollout(house, field, float(x), float(z), heading, params.forward_meters, params.turn_degrees, budget)
            end = gt["locations"][-1]
            if not gt["stopped"] or field.distance(end) >= STOP_DISTANCE:
                continue
            text, route = generate_instruction(house, path, heading, params.kind, rng)
            if not rmin <= len(route.rooms) <= rmax or not (route.stop_landmark or route.stop_centre):
                continue
            ep = Episode(
                episode_id=episode_id,
                scene_id=house.house_id,
                instruction=text,
                start_position=[float(x), 0.0, float(z)],
                start_rotation=heading_to_quaternion(heading),
                reference_path=[[px, 0.0, pz] for px, pz in reference_points(path)],
                goals=[{"position": [goal[0], 0.0, goal[1]], "radius": params.success_distance}],
                trajectory_id=int(episode_id),
                geodesic_distance=round(d, 4),
                info={"instruction": _instruction_fields(params.kind, episode_id), "info": {}},
            )
            entry = {"locations": gt["locations"], "actions": gt["actions"], "forward_steps": gt["forward_steps"]}
            if wlo <= len(text.split()) <= whi:
                return ep, entry
            fallback = fallback or (ep, entry)  # right path, instruction a little out of range
    return fallback


def _instruction_fields(kind: str, episode_id: str) -> dict:
    if kind == "rxr":  # RxR-CE carries these; one English guide per path here
        return {"instruction_id": int(episode_id), "language": "en-US", "annotator_id": 0, "edit_distance": 0.0}
    return {}


def generate_split(params: GenerationParams, split: str, budget: int = 500) -> tuple[list[Episode], dict, list[House]]:
    if split not in SPLIT_HOUSES:
        raise ConfigError(f"unknown split {split!r}; valid: {', '.join(SPLIT_HOUSES)}")
    if params.kind not in PATH_RANGE:
        raise ConfigError(f"unknown kind {params.kind!r}; valid: {', '.join(PATH_RANGE)}")
    houses = houses_for(params, split)
    episodes: list[Episode] = []
    gt: dict[str, dict] = {}
    for i, house in enumerate(houses):
        geo = Geodesic(house)
        rng = np.random.default_rng([params.seed, _code(params.kind), _code(split), i])
        for _ in range(params.episodes_per_house):
            made = sample_episode(house, geo, params, rng, str(len(episodes) + 1), budget)
            if made is None:
                continue  # rare: a house with no path in range
            ep, entry = made
            episodes.append(ep)
            gt[ep.episode_id] = entry
    return episodes, gt, houses


# -- cache -----------------------------------------------------------------------------------

def default_root() -> Path:
    base = os.environ.get("NAVHARNESS_DATA")
    return Path(base).expanduser() / "embedded" if base else Path("~/.cache/navharness/embedded").expanduser()


def split_files(root: Path, split: str) -> dict[str, Path]:
    d = Path(root) / split
    return {"episodes": d / f"{split}.json.gz", "gt": d / f"{split}_gt.json.gz", "houses": d / "houses.json.gz"}


def write_split(root: Path, params: GenerationParams, split: str, budget: int = 500) -> Path:
    """Generate one split under root/split atomically (a finished split is never overwritten)."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    episodes, gt, houses = generate_split(params, split, budget)
    tmp = Path(tempfile.mkdtemp(dir=root, prefix=f".{split}-"))
    try:
        vlnce.write_episodes(tmp / f"{split}.json.gz", episodes)
        vlnce.write_ground_truth(tmp / f"{split}_gt.json.gz", gt)
        (tmp / "houses.json.gz").write_bytes(gzip.compress(json.dumps({"houses": [h.to_dict() for h in houses]}).encode()))
        (tmp / "params.json").write_text(json.dumps({**asdict(params), "split": split}, indent=1))
        try:
            os.replace(tmp, root / split)
        except OSError:
            if not split_files(root, split)["episodes"].exists():
                raise
            shutil.rmtree(tmp, ignore_errors=True)  # someone else finished first: keep theirs
        if not (root / "params.json").exists():
            (root / "params.json").write_text(json.dumps(asdict(params), indent=1))
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return root


def ensure_split(params: GenerationParams, split: str, data_dir: str | None = None, budget: int = 500) -> Path:
    """The root directory holding `split`, generating it if missing.

    With `data_dir`, a split already there is used as is (whatever made it); otherwise it is
    generated there. Without it, the split lives in the default cache under the params' key.
    """
    root = Path(data_dir).expanduser() if data_dir else default_root() / params.key()
    if not split_files(root, split)["episodes"].exists():
        write_split(root, params, split, budget)
    return root


def load_houses(path: Path) -> dict[str, House]:
    if not Path(path).is_file():
        raise ConfigError(f"embedded house file not found: {path}")
    data = json.loads(gzip.decompress(Path(path).read_bytes()))
    return {h["house_id"]: House.from_dict(h) for h in data["houses"]}


def load_split(root: Path, split: str) -> tuple[list[Episode], dict[str, dict], dict[str, House]]:
    files = split_files(root, split)
    episodes = vlnce.load_episodes(files["episodes"])
    gt = vlnce.load_ground_truth(files["gt"]) if files["gt"].exists() else {}
    houses = load_houses(files["houses"])
    missing = sorted({e.scene_id for e in episodes} - set(houses))
    if missing:
        raise ConfigError(f"{files['houses']}: no geometry for scene(s) {', '.join(missing[:3])}")
    return episodes, gt, houses


def summarize(episodes: list[Episode]) -> dict:
    """Distances and instruction lengths of a split (for the generation command)."""
    d = [e.geodesic_distance or 0.0 for e in episodes]
    w = [len(e.instruction.split()) for e in episodes]
    ref = [path_length([(p[0], p[2]) for p in e.reference_path]) for e in episodes]
    f = lambda v: {"min": round(min(v), 2), "mean": round(sum(v) / len(v), 2), "max": round(max(v), 2)}  # noqa: E731
    return {"episodes": len(episodes), "houses": len({e.scene_id for e in episodes}),
            "geodesic_distance": f(d), "reference_length": f(ref), "instruction_words": f(w)} if episodes else {"episodes": 0}
