"""The VLN-CE dataset format: episode files and ground-truth files.

Used by both the embedded benchmark and the habitat environment, so a split written by
one is read by the other (and by jacobkrantz/VLN-CE itself).

Episode file ``{split}.json.gz`` (gzip JSON; a plain ``.json`` also loads)::

    {"episodes": [{"episode_id", "trajectory_id", "scene_id",
                   "start_position": [x, y, z], "start_rotation": [x, y, z, w],
                   "instruction": {"instruction_text", ...},
                   "reference_path": [[x, y, z], ...],
                   "goals": [{"position": [x, y, z], "radius": r}],
                   "info": {"geodesic_distance": d}}, ...],
     "instruction_vocab": {...}}

R2R-CE (VLN-CE v1-3) instructions also carry ``instruction_tokens``; RxR-CE instructions
carry ``instruction_id``, ``language`` ("en-US", "en-IN", "hi-IN", "te-IN"), ``annotator_id``,
``edit_distance`` and ``timed_instruction``. Nothing is dropped: on an `Episode`,
``info["instruction"]`` holds every instruction field except the text, ``info["info"]`` the
episode's ``info`` dict, and any other top-level key keeps its own name. `write_episodes`
rebuilds the file from exactly these, so load -> write -> load is lossless.

Ground truth ``{split}_gt.json.gz``: ``{episode_id: {"locations": [[x, y, z], ...],
"actions": [...], "forward_steps": n}}``. VLN-CE's nDTW uses ``locations`` as its reference.
"""

from __future__ import annotations

import gzip
import json
import os
import tempfile
import zlib
from pathlib import Path
from typing import Any, Iterable, Sequence

from navharness.registry import ConfigError
from navharness.types import Episode

# Top-level episode keys that map onto Episode fields; everything else goes to Episode.info.
_MAPPED = {
    "episode_id", "trajectory_id", "scene_id", "start_position", "start_rotation",
    "instruction", "reference_path", "goals", "info",
}
_REQUIRED = ("episode_id", "scene_id", "start_position", "start_rotation", "instruction", "reference_path", "goals")


def _read_json(path: str | os.PathLike, what: str) -> Any:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{what} not found: {p}")
    try:
        raw = p.read_bytes()
        if raw[:2] == b"\x1f\x8b":  # gzip magic: decide by content, not by the file name
            raw = gzip.decompress(raw)
        return json.loads(raw.decode("utf-8"))
    except (OSError, EOFError, zlib.error, UnicodeDecodeError, json.JSONDecodeError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ConfigError(f"{what} {p} is not valid gzip/JSON: {reason}") from None


def _write_json(path: str | os.PathLike, data: Any) -> None:
    """Write atomically (temp file in the same directory + os.replace); gzip unless the name is .json."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    payload = json.dumps(data).encode("utf-8")
    if p.suffix != ".json":
        payload = gzip.compress(payload)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(payload)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _is_vector(value: Any, n: int) -> bool:
    return isinstance(value, (list, tuple)) and len(value) == n and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
    )


def _parse_episode(raw: Any, index: int, path: Path) -> Episode:
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: episode #{index} is not an object")
    name = f"episode {raw.get('episode_id', '#' + str(index))}"
    for key in _REQUIRED:
        if key not in raw:
            raise ConfigError(f"{path}: {name} has no '{key}'")
    instruction = raw["instruction"]
    if not isinstance(instruction, dict) or "instruction_text" not in instruction:
        raise ConfigError(f"{path}: {name} has no 'instruction.instruction_text'")
    if not _is_vector(raw["start_position"], 3):
        raise ConfigError(f"{path}: {name}: 'start_position' must be [x, y, z]")
    if not _is_vector(raw["start_rotation"], 4):
        raise ConfigError(f"{path}: {name}: 'start_rotation' must be a quaternion [x, y, z, w]")
    if not isinstance(raw["reference_path"], list) or not all(_is_vector(p, 3) for p in raw["reference_path"]):
        raise ConfigError(f"{path}: {name}: 'reference_path' must be a list of [x, y, z]")
    goals = raw["goals"]
    if not isinstance(goals, list) or not goals or not all(isinstance(g, dict) and _is_vector(g.get("position"), 3) for g in goals):
        raise ConfigError(f"{path}: {name}: 'goals' must be a non-empty list of {{position: [x, y, z], radius}}")
    ep_info = raw.get("info") or {}
    if not isinstance(ep_info, dict):
        raise ConfigError(f"{path}: {name}: 'info' must be an object")

    info: dict[str, Any] = {k: v for k, v in raw.items() if k not in _MAPPED}
    info["instruction"] = {k: v for k, v in instruction.items() if k != "instruction_text"}
    info["info"] = dict(ep_info)
    geo = ep_info.get("geodesic_distance")
    return Episode(
        episode_id=str(raw["episode_id"]),
        scene_id=str(raw["scene_id"]),
        instruction=str(instruction["instruction_text"]),
        start_position=[float(v) for v in raw["start_position"]],
        start_rotation=[float(v) for v in raw["start_rotation"]],
        reference_path=[[float(v) for v in p] for p in raw["reference_path"]],
        goals=[dict(g) for g in goals],
        trajectory_id=raw.get("trajectory_id"),
        geodesic_distance=None if geo is None else float(geo),
        info=info,
    )


def episode_language(episode: Episode) -> str:
    """The instruction's language code; R2R-CE has none and is English ("en")."""
    return str(episode.info.get("instruction", {}).get("language") or "en")


def language_matches(code: str, wanted: str | Sequence[str] | None) -> bool:
    """"en" matches "en-US" and "en-IN"; "hi-IN" matches only itself; None or "*" match all."""
    if wanted is None:
        return True
    wanted = [wanted] if isinstance(wanted, str) else list(wanted)
    code = code.lower()
    for w in (w.strip().lower() for w in wanted):
        if w == "*" or code == w or code.startswith(w + "-"):
            return True
    return False


def load_episodes(path: str | os.PathLike, language: str | Sequence[str] | None = None) -> list[Episode]:
    """Read a VLN-CE episode file; `language` keeps matching instructions (see `language_matches`)."""
    p = Path(path)
    data = _read_json(p, "VLN-CE episode file")
    if not isinstance(data, dict) or not isinstance(data.get("episodes"), list):
        raise ConfigError(f"{p}: not a VLN-CE episode file (expected an object with an 'episodes' list)")
    if not data["episodes"]:
        raise ConfigError(f"{p}: the split has no episodes")
    episodes = [_parse_episode(raw, i, p) for i, raw in enumerate(data["episodes"])]
    kept = [e for e in episodes if language_matches(episode_language(e), language)]
    if not kept:
        found = sorted({episode_language(e) for e in episodes})
        raise ConfigError(f"{p}: no episodes in language {language!r}; languages in the file: {', '.join(found)}")
    return kept


def load_ground_truth(path: str | os.PathLike) -> dict[str, dict]:
    """Read ``{split}_gt.json.gz``: episode id (as str) -> {locations, actions, forward_steps}."""
    p = Path(path)
    data = _read_json(p, "VLN-CE ground-truth file")
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: not a VLN-CE ground-truth file (expected an object keyed by episode id)")
    if not data:
        raise ConfigError(f"{p}: the ground-truth file has no episodes")
    out: dict[str, dict] = {}
    for key, entry in data.items():
        if not isinstance(entry, dict) or "locations" not in entry:
            raise ConfigError(f"{p}: episode {key} has no 'locations'")
        if not isinstance(entry["locations"], list) or not all(_is_vector(x, 3) for x in entry["locations"]):
            raise ConfigError(f"{p}: episode {key}: 'locations' must be a list of [x, y, z]")
        out[str(key)] = entry
    return out


def episode_to_dict(episode: Episode) -> dict[str, Any]:
    """The VLN-CE JSON object of one episode (inverse of the loader)."""
    info = dict(episode.info)
    instruction = {"instruction_text": episode.instruction, **info.pop("instruction", {})}
    ep_info = dict(info.pop("info", {}))
    if episode.geodesic_distance is not None:
        ep_info["geodesic_distance"] = episode.geodesic_distance
    out: dict[str, Any] = {
        "episode_id": episode.episode_id,
        "trajectory_id": episode.trajectory_id,
        "scene_id": episode.scene_id,
        "start_position": list(episode.start_position),
        "start_rotation": list(episode.start_rotation),
        "instruction": instruction,
        "reference_path": [list(p) for p in episode.reference_path],
        "goals": [dict(g) for g in episode.goals],
        "info": ep_info,
    }
    out.update(info)  # any other top-level keys the source file had
    return out


def write_episodes(path: str | os.PathLike, episodes: Iterable[Episode], extra: dict | None = None) -> None:
    """Write an episode file; `extra` adds top-level keys (e.g. ``instruction_vocab``)."""
    data: dict[str, Any] = {**(extra or {}), "episodes": [episode_to_dict(e) for e in episodes]}
    _write_json(path, data)


def write_ground_truth(path: str | os.PathLike, gt: dict) -> None:
    _write_json(path, {str(k): v for k, v in gt.items()})
