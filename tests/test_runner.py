"""The runner: records on disk, error isolation, resume without loss or duplication."""

from __future__ import annotations

import json

import pytest
from omegaconf import OmegaConf

from navharness.registry import ConfigError
from navharness.results import read_jsonl
from navharness.runner import run_job, summarize, validate

import fakes  # noqa: F401  (registers env=line)

GOAL = json.dumps({"goal": "walk to the end", "question": "at the end?", "is_final": True})
ACT = json.dumps({"actions": [{"action": "FORWARD", "count": 20}]})
VERIFY = [json.dumps({"answer": "at the end", "completed": True, "stop": True})]
MEMORY = json.dumps({"route_summary": "walked", "verification_outcomes": []})


def make_cfg(**run):
    return OmegaConf.create({
        "env": {"name": "line", "episodes": 3, "fail_episode": run.pop("fail_episode", ""),
                "fail_evaluate": run.pop("fail_evaluate", "")},
        "backbone": {"name": "scripted", "replies": {"goal": [GOAL], "visuomotor": [ACT], "verify": VERIFY, "memory": [MEMORY]}},
        "memory": {"name": "goal"},
        "verifier": {"name": "llm"},
        "harness": {"name": "navharness"},
        "logger": {"name": "none"},
        "run": {"progress": False, **run},
    })


async def test_run_writes_episode_call_and_summary_files(tmp_path):
    summary = await run_job(make_cfg(), str(tmp_path))
    episodes = read_jsonl(tmp_path / "episodes.jsonl")
    calls = read_jsonl(tmp_path / "calls.jsonl")
    assert sorted(e["episode_id"] for e in episodes) == ["0", "1", "2"]
    for e in episodes:
        assert e["status"] == "ok" and e["end_reason"] == "stop"
        # 20 forwards reach the goal at x=5.0, then the verified STOP
        assert e["sr"] == 1.0 and e["ne"] == 0.0 and e["steps"] == 21 and e["decisions"] == 1
        own = [c for c in calls if c["episode_id"] == e["episode_id"]]
        assert [c["role"] for c in own] == ["goal", "visuomotor", "verify", "memory"]
        assert e["tokens"]["calls"] == 4
        assert e["tokens"]["total_tokens"] == sum(c["input_tokens"] + c["output_tokens"] for c in own) > 0
        assert e["tokens_by_role"]["verify"]["calls"] == 1
        assert e["input_per_decision"][0]["input_tokens"] == own[1]["input_tokens"]
        assert (tmp_path / "traces" / f"{e['episode_id']}.json").exists()
        assert (tmp_path / "traces" / e["episode_id"] / "frame_0000.jpg").exists()
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["sr"] == summary["sr"] == 1.0 and on_disk["episodes"] == 3
    assert {"sr", "spl", "ndtw", "ne", "osr"} <= set(on_disk)
    assert on_disk["efficiency"]["episodes"] == 3 and on_disk["efficiency"]["excluded_incomplete_usage"] == 0


async def test_one_failing_episode_does_not_stop_the_others(tmp_path):
    await run_job(make_cfg(fail_episode="1"), str(tmp_path))
    by_id = {e["episode_id"]: e for e in read_jsonl(tmp_path / "episodes.jsonl")}
    assert by_id["1"]["status"] == "error" and "scene failed to load" in by_id["1"]["error"]
    assert by_id["0"]["status"] == by_id["2"]["status"] == "ok"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["errors"] == 1 and summary["ok"] == 2


async def test_a_failing_evaluator_is_recorded_and_every_episode_still_closes(tmp_path):
    fakes.LineEpisode.closed.clear()
    await run_job(make_cfg(fail_evaluate="2"), str(tmp_path))
    by_id = {e["episode_id"]: e for e in read_jsonl(tmp_path / "episodes.jsonl")}
    assert by_id["2"]["status"] == "error" and by_id["2"]["error"] == "evaluate: RuntimeError: evaluator lost the path"
    assert by_id["2"]["metrics"] == {} and by_id["2"]["end_reason"] == "stop"  # the episode itself ran
    assert by_id["0"]["status"] == by_id["1"]["status"] == "ok" and by_id["0"]["sr"] == 1.0
    assert sorted(fakes.LineEpisode.closed) == ["0", "1", "2"]


async def test_resume_runs_every_episode_exactly_once(tmp_path):
    await run_job(make_cfg(episodes=1), str(tmp_path))  # episode 0 committed
    committed = read_jsonl(tmp_path / "episodes.jsonl")
    # a crash while episode 1 was running: its calls are on disk, its record is torn
    with open(tmp_path / "calls.jsonl", "a") as f:
        f.write(json.dumps({"episode_id": "1", "attempt_id": "dead", "role": "goal"}) + "\n")
    with open(tmp_path / "episodes.jsonl", "a") as f:
        f.write('{"episode_id": "1", "status": "o')
    with pytest.raises(ConfigError, match="run.resume=true"):
        await run_job(make_cfg(), str(tmp_path))
    await run_job(make_cfg(resume=True), str(tmp_path))
    episodes = read_jsonl(tmp_path / "episodes.jsonl")
    assert sorted(e["episode_id"] for e in episodes) == ["0", "1", "2"]
    assert episodes[0] == committed[0]  # the committed episode was not rerun
    calls = read_jsonl(tmp_path / "calls.jsonl")
    assert not any(c["attempt_id"] == "dead" for c in calls)
    attempts = {e["episode_id"]: e["attempt_id"] for e in episodes}
    assert all(c["attempt_id"] == attempts[c["episode_id"]] for c in calls)


def test_corrupt_line_in_the_middle_is_an_error(tmp_path):
    path = tmp_path / "episodes.jsonl"
    path.write_text('{"episode_id": "0"}\nnot json\n{"episode_id": "1"}\n')
    with pytest.raises(ConfigError, match="line 2 is corrupt"):
        read_jsonl(path, repair=True)


def test_validation_names_the_bad_key():
    cfg = make_cfg()
    cfg.run.episodes = "many"
    with pytest.raises(ConfigError, match="run: .*episodes"):
        validate(cfg)
    cfg = make_cfg()
    cfg.memory = OmegaConf.create({"name": "gaol"})
    with pytest.raises(ConfigError, match="valid choices: goal, none, truncate"):
        validate(cfg)
    cfg = make_cfg()
    cfg.memory = OmegaConf.create({"name": "truncate", "keep_last": "lots"})
    with pytest.raises(ConfigError, match="keep_last"):
        validate(cfg)


def test_summary_excludes_incomplete_usage_from_efficiency_only():
    def rec(sr, total, complete):
        tokens = {k: 0 for k in ("input_tokens", "cached_tokens", "output_tokens", "cost", "images_per_decision",
                                 "text_chars_per_decision", "decisions", "calls")}
        return {"status": "ok", "metrics": {"sr": sr}, "tokens": {**tokens, "total_tokens": total, "usage_complete": complete}}
    s = summarize([rec(1.0, 100, True), rec(0.0, 300, True), rec(1.0, 10_000, False)])
    assert s["sr"] == pytest.approx(2 / 3)
    assert s["efficiency"]["total_tokens"] == 200 and s["efficiency"]["excluded_incomplete_usage"] == 1
