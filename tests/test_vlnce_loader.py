"""The VLN-CE dataset format: fixtures written in the real R2R-CE v1-3 and RxR-CE schemas."""

import gzip
import json

import pytest

from navharness.registry import ConfigError
from navharness.vlnce import (
    episode_language,
    episode_to_dict,
    load_episodes,
    load_ground_truth,
    write_episodes,
    write_ground_truth,
)


def r2r_episode(eid=1, traj=4, text="Walk past the sofa and stop at the door."):
    return {
        "episode_id": eid,  # R2R-CE ids are ints in the file
        "trajectory_id": traj,
        "scene_id": "mp3d/zsNo4HB9uLZ/zsNo4HB9uLZ.glb",
        "start_position": [1.0, 0.1, -2.0],
        "start_rotation": [0.0, 0.7, 0.0, 0.7],
        "info": {"geodesic_distance": 6.4},
        "goals": [{"position": [4.0, 0.1, -5.0], "radius": 3.0}],
        "instruction": {"instruction_text": text, "instruction_tokens": [5, 9, 2, 0]},
        "reference_path": [[1.0, 0.1, -2.0], [2.5, 0.1, -3.0], [4.0, 0.1, -5.0]],
    }


def rxr_episode(eid, lang):
    return {
        "episode_id": str(eid),
        "trajectory_id": 77,
        "scene_id": "mp3d/2azQ1b91cZZ/2azQ1b91cZZ.glb",
        "start_position": [0.0, 0.0, 0.0],
        "start_rotation": [0.0, 0.0, 0.0, 1.0],
        "info": {"geodesic_distance": 9.1},
        "goals": [{"position": [5.0, 0.0, 7.0], "radius": 3.0}],
        "instruction": {
            "instruction_id": str(100 + eid),
            "instruction_text": f"instruction {eid} in {lang}",
            "language": lang,
            "annotator_id": "3",
            "edit_distance": 0.12,
            "timed_instruction": [{"word": "walk", "start_time": 0.5, "end_time": 0.9}],
        },
        "reference_path": [[0.0, 0.0, 0.0], [5.0, 0.0, 7.0]],
    }


R2R_VOCAB = {"word_list": ["<PAD>", "<UNK>", "walk"], "num_vocab": 3, "UNK_INDEX": 1, "PAD_INDEX": 0}
RXR_LANGS = ["en-US", "en-IN", "hi-IN", "te-IN"]


def write_raw(path, data, compress=True):
    payload = json.dumps(data).encode()
    path.write_bytes(gzip.compress(payload) if compress else payload)
    return path


@pytest.fixture
def r2r_file(tmp_path):
    data = {"episodes": [r2r_episode(1, 4), r2r_episode(2, 4, "Turn left.")], "instruction_vocab": R2R_VOCAB}
    return write_raw(tmp_path / "val_unseen.json.gz", data)


@pytest.fixture
def rxr_file(tmp_path):
    data = {"episodes": [rxr_episode(i, lang) for i, lang in enumerate(RXR_LANGS)]}
    return write_raw(tmp_path / "val_unseen_guide.json.gz", data)


def test_vlnce_r2r_fields(r2r_file):
    eps = load_episodes(r2r_file)
    assert [e.episode_id for e in eps] == ["1", "2"]
    e = eps[0]
    assert e.scene_id == "mp3d/zsNo4HB9uLZ/zsNo4HB9uLZ.glb"
    assert e.instruction.startswith("Walk past")
    assert e.start_position == [1.0, 0.1, -2.0] and e.start_rotation == [0.0, 0.7, 0.0, 0.7]
    assert e.goals == [{"position": [4.0, 0.1, -5.0], "radius": 3.0}]
    assert len(e.reference_path) == 3 and e.trajectory_id == 4
    assert e.geodesic_distance == 6.4
    assert e.info["instruction"] == {"instruction_tokens": [5, 9, 2, 0]}
    assert e.info["info"] == {"geodesic_distance": 6.4}
    assert episode_language(e) == "en"


def test_vlnce_r2r_passes_english_filter(r2r_file):
    assert len(load_episodes(r2r_file, language="en")) == 2
    with pytest.raises(ConfigError, match="no episodes in language 'hi'"):
        load_episodes(r2r_file, language="hi")


def test_vlnce_rxr_instruction_fields(rxr_file):
    eps = load_episodes(rxr_file)
    assert [episode_language(e) for e in eps] == RXR_LANGS
    ins = eps[2].info["instruction"]
    assert ins["language"] == "hi-IN" and ins["instruction_id"] == "102"
    assert ins["annotator_id"] == "3" and ins["edit_distance"] == 0.12
    assert ins["timed_instruction"][0]["word"] == "walk"


@pytest.mark.parametrize(
    "language, expected",
    [
        (None, RXR_LANGS),
        ("*", RXR_LANGS),
        ("en", ["en-US", "en-IN"]),
        ("EN", ["en-US", "en-IN"]),
        ("en-IN", ["en-IN"]),
        ("hi", ["hi-IN"]),
        ("te-IN", ["te-IN"]),
        (["hi-IN", "te"], ["hi-IN", "te-IN"]),
    ],
)
def test_vlnce_rxr_language_filter(rxr_file, language, expected):
    assert [episode_language(e) for e in load_episodes(rxr_file, language)] == expected


def test_vlnce_language_filter_no_match_names_languages(rxr_file):
    with pytest.raises(ConfigError, match="en-IN, en-US, hi-IN, te-IN"):
        load_episodes(rxr_file, language="fr")


def test_vlnce_round_trip_is_lossless(tmp_path, rxr_file):
    raw = json.loads(gzip.decompress(rxr_file.read_bytes()))
    eps = load_episodes(rxr_file)
    assert [episode_to_dict(e) for e in eps] == raw["episodes"]
    out = tmp_path / "out" / "val_unseen.json.gz"
    write_episodes(out, eps, extra={"instruction_vocab": R2R_VOCAB})
    assert out.read_bytes()[:2] == b"\x1f\x8b"
    written = json.loads(gzip.decompress(out.read_bytes()))
    assert written["instruction_vocab"] == R2R_VOCAB
    assert load_episodes(out) == eps


def test_vlnce_r2r_round_trip_writes_str_ids(tmp_path, r2r_file):
    eps = load_episodes(r2r_file)
    out = tmp_path / "copy.json.gz"
    write_episodes(out, eps)
    again = load_episodes(out)
    assert again == eps
    first = json.loads(gzip.decompress(out.read_bytes()))["episodes"][0]
    assert first == {**r2r_episode(1, 4), "episode_id": "1"}


def test_vlnce_extra_top_level_keys_survive(tmp_path):
    ep = {**r2r_episode(), "start_room": "hall"}
    src = write_raw(tmp_path / "s.json.gz", {"episodes": [ep]})
    loaded = load_episodes(src)
    assert loaded[0].info["start_room"] == "hall"
    assert episode_to_dict(loaded[0])["start_room"] == "hall"


def test_vlnce_plain_json_loads_and_writes(tmp_path):
    src = write_raw(tmp_path / "val_seen.json", {"episodes": [r2r_episode()]}, compress=False)
    eps = load_episodes(src)
    out = tmp_path / "w.json"
    write_episodes(out, eps)
    assert json.loads(out.read_text())["episodes"][0]["episode_id"] == "1"


def test_vlnce_atomic_write_overwrites_and_leaves_no_temp(tmp_path, r2r_file):
    eps = load_episodes(r2r_file)
    out = tmp_path / "o" / "x.json.gz"
    write_episodes(out, eps)
    write_episodes(out, eps[:1])
    assert len(load_episodes(out)) == 1
    assert [p.name for p in out.parent.iterdir()] == ["x.json.gz"]


def test_vlnce_ground_truth_round_trip(tmp_path):
    gt = {
        "1": {"locations": [[1.0, 0.1, -2.0], [1.0, 0.1, -2.25]], "actions": [1, 0], "forward_steps": 1},
        "2": {"locations": [[0.0, 0.0, 0.0]], "actions": [0], "forward_steps": 0},
    }
    path = tmp_path / "val_unseen_gt.json.gz"
    write_ground_truth(path, {1: gt["1"], "2": gt["2"]})  # int keys are written as str
    assert load_ground_truth(path) == gt


# --- errors: one line, a ConfigError, naming the problem ------------------------------------


def one_line_error(fn, *args):
    with pytest.raises(ConfigError) as info:
        fn(*args)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def test_vlnce_missing_file(tmp_path):
    assert "not found" in one_line_error(load_episodes, tmp_path / "nope.json.gz")
    assert "not found" in one_line_error(load_ground_truth, tmp_path / "nope_gt.json.gz")


def test_vlnce_corrupt_gzip(tmp_path):
    bad = tmp_path / "bad.json.gz"
    bad.write_bytes(b"\x1f\x8b\x08\x00garbage")
    assert "not valid gzip/JSON" in one_line_error(load_episodes, bad)
    truncated = tmp_path / "trunc.json.gz"
    truncated.write_bytes(gzip.compress(json.dumps({"episodes": [r2r_episode()]}).encode())[:-12])
    assert "not valid gzip/JSON" in one_line_error(load_episodes, truncated)


def test_vlnce_corrupt_json(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"episodes": [')
    assert "not valid gzip/JSON" in one_line_error(load_episodes, bad)
    badgz = tmp_path / "bad_gt.json.gz"
    badgz.write_bytes(gzip.compress(b"{not json"))
    assert "not valid gzip/JSON" in one_line_error(load_ground_truth, badgz)


@pytest.mark.parametrize("key", ["episode_id", "scene_id", "start_position", "start_rotation", "goals", "reference_path", "instruction"])
def test_vlnce_missing_key_names_key_and_episode(tmp_path, key):
    ep = r2r_episode(eid=7)
    del ep[key]
    path = write_raw(tmp_path / "e.json.gz", {"episodes": [r2r_episode(1), ep]})
    msg = one_line_error(load_episodes, path)
    assert f"'{key}'" in msg
    assert ("episode 7" in msg) if key != "episode_id" else ("episode #1" in msg)


def test_vlnce_missing_instruction_text(tmp_path):
    ep = r2r_episode(eid=3)
    ep["instruction"] = {"instruction_tokens": []}
    path = write_raw(tmp_path / "e.json.gz", {"episodes": [ep]})
    assert "episode 3 has no 'instruction.instruction_text'" in one_line_error(load_episodes, path)


def test_vlnce_wrong_shapes(tmp_path):
    ep = r2r_episode(eid=3)
    ep["start_rotation"] = [0, 0, 1]
    path = write_raw(tmp_path / "e.json.gz", {"episodes": [ep]})
    assert "start_rotation" in one_line_error(load_episodes, path)
    ep = r2r_episode(eid=3)
    ep["goals"] = []
    path = write_raw(tmp_path / "g.json.gz", {"episodes": [ep]})
    assert "goals" in one_line_error(load_episodes, path)


def test_vlnce_wrong_top_level_schema(tmp_path):
    path = write_raw(tmp_path / "e.json.gz", [r2r_episode()])
    assert "'episodes' list" in one_line_error(load_episodes, path)
    path = write_raw(tmp_path / "gt.json.gz", {"1": {"actions": [0]}})
    assert "episode 1 has no 'locations'" in one_line_error(load_ground_truth, path)


def test_vlnce_empty_split(tmp_path):
    path = write_raw(tmp_path / "e.json.gz", {"episodes": [], "instruction_vocab": R2R_VOCAB})
    assert "no episodes" in one_line_error(load_episodes, path)
    path = write_raw(tmp_path / "gt.json.gz", {})
    assert "no episodes" in one_line_error(load_ground_truth, path)
