"""Episode generation: determinism, the VLN-CE schema (through navharness.vlnce), splits, cache."""

import gzip
import json
import math

import pytest

from navharness import vlnce
from navharness.plugins.envs.embedded.__main__ import main as cli
from navharness.plugins.envs.embedded.episodes import (
    PATH_RANGE, GenerationParams, ensure_split, load_split, split_files, write_split,
)
from navharness.plugins.envs.embedded.oracle import quaternion_to_heading

PARAMS = GenerationParams(kind="r2r", seed=3, num_houses=2, episodes_per_house=3)
TINY = GenerationParams(kind="r2r", seed=3, num_houses=1, episodes_per_house=2)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return write_split(tmp_path_factory.mktemp("embedded"), PARAMS, "val_unseen")


def _raw(path):
    return json.loads(gzip.decompress(path.read_bytes()))


def test_generation_is_deterministic(root, tmp_path):
    other = write_split(tmp_path, PARAMS, "val_unseen")
    for key in ("episodes", "gt", "houses"):
        assert _raw(split_files(other, "val_unseen")[key]) == _raw(split_files(root, "val_unseen")[key])
    changed = write_split(tmp_path / "b", GenerationParams(kind="r2r", seed=4, num_houses=1, episodes_per_house=2), "val_unseen")
    assert _raw(split_files(changed, "val_unseen")["houses"]) != _raw(split_files(root, "val_unseen")["houses"])


def test_vlnce_schema_and_round_trip(root, tmp_path):
    files = split_files(root, "val_unseen")
    raw = _raw(files["episodes"])["episodes"]
    assert len(raw) == 6
    for e in raw:
        assert set(e) >= {"episode_id", "trajectory_id", "scene_id", "start_position", "start_rotation",
                          "instruction", "reference_path", "goals", "info"}
        assert isinstance(e["instruction"]["instruction_text"], str)
        assert len(e["start_position"]) == 3 and len(e["start_rotation"]) == 4
        assert e["info"]["geodesic_distance"] > 0
    episodes = vlnce.load_episodes(files["episodes"])
    vlnce.write_episodes(tmp_path / "again.json.gz", episodes)
    assert vlnce.load_episodes(tmp_path / "again.json.gz") == episodes
    gt = vlnce.load_ground_truth(files["gt"])
    assert set(gt) == {e.episode_id for e in episodes}
    vlnce.write_ground_truth(tmp_path / "gt.json.gz", gt)
    assert vlnce.load_ground_truth(tmp_path / "gt.json.gz") == gt


def test_episode_geometry(root):
    episodes, gt, houses = load_split(root, "val_unseen")
    lo, hi = PATH_RANGE["r2r"]
    for e in episodes:
        house = houses[e.scene_id]
        assert lo <= e.geodesic_distance <= hi
        assert e.reference_path[0] == e.start_position
        assert e.reference_path[-1] == e.goals[0]["position"]
        assert all(p[1] == 0.0 for p in e.reference_path + [e.start_position, e.goals[0]["position"]])
        assert all(math.dist(a, b) <= 2.0 + 1e-6 for a, b in zip(e.reference_path, e.reference_path[1:]))
        assert e.goals[0]["radius"] == 3.0
        qx, qy, qz, qw = e.start_rotation
        assert qx == qz == 0.0 and qy * qy + qw * qw == pytest.approx(1.0)
        assert house.room_at(e.start_position[0], e.start_position[2]) != house.room_at(e.goals[0]["position"][0], e.goals[0]["position"][2])
        g = gt[e.episode_id]
        assert g["locations"][0] == e.start_position
        assert g["actions"][-1] == 0 and g["actions"].count(0) == 1
        assert g["forward_steps"] == g["actions"].count(1)
        assert len(g["locations"]) == len(g["actions"])  # start + one per movement primitive
        assert math.isfinite(quaternion_to_heading(e.start_rotation))


def test_seen_and_unseen_houses_are_disjoint(tmp_path):
    seen = set(load_split(write_split(tmp_path, TINY, "val_seen"), "val_seen")[2])
    train = set(load_split(write_split(tmp_path, TINY, "train"), "train")[2])
    unseen = set(load_split(write_split(tmp_path, TINY, "val_unseen"), "val_unseen")[2])
    assert seen == train and not seen & unseen
    e_seen = vlnce.load_episodes(split_files(tmp_path, "val_seen")["episodes"])
    e_train = vlnce.load_episodes(split_files(tmp_path, "train")["episodes"])
    assert [e.start_position for e in e_seen] != [e.start_position for e in e_train]


def test_cache_is_keyed_and_reused(tmp_path, monkeypatch):
    monkeypatch.setenv("NAVHARNESS_DATA", str(tmp_path))
    root = ensure_split(TINY, "val_unseen")
    assert root == tmp_path / "embedded" / TINY.key()
    f = split_files(root, "val_unseen")["episodes"]
    stamp = f.stat().st_mtime_ns
    assert ensure_split(TINY, "val_unseen") == root and f.stat().st_mtime_ns == stamp
    other = GenerationParams(kind="r2r", seed=3, num_houses=1, episodes_per_house=2, turn_degrees=30.0)
    assert other.key() != TINY.key()
    assert [p.name for p in root.iterdir() if p.name.startswith(".")] == []  # no temp dirs left behind


def test_generate_command(tmp_path, capsys):
    assert cli(["generate", "--out", str(tmp_path), "--splits", "val_unseen", "--houses", "1", "--episodes-per-house", "2"]) == 0
    assert split_files(tmp_path, "val_unseen")["gt"].exists()
    assert "val_unseen" in capsys.readouterr().out
