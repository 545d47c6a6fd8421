"""Whole-program reliability through the CLI: kill -9 and resume, and secrets on disk."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import SMALL_EMBEDDED


def cli(args: list[str], cwd: Path, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "navharness.cli", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, **(env or {})})


def lines(path: Path) -> list[dict]:
    text = path.read_text() if path.exists() else ""
    assert text == "" or text.endswith("\n"), f"{path.name} ends with a torn line"
    return [json.loads(line) for line in text.splitlines()]  # every line must parse


@pytest.mark.parametrize("trial", range(3))
def test_kill_9_then_resume_loses_and_duplicates_nothing(trial, tmp_path, embedded_data):
    run_dir = tmp_path / "run"
    args = ["run.episodes=6", "run.concurrency=2", "run.max_interactions=12", "run.progress=false",
            f"env.data_dir={embedded_data}", f"hydra.run.dir={run_dir}", *SMALL_EMBEDDED]
    proc = cli(args, tmp_path)
    # kill at a random point, counted in model calls (a full run makes about 150)
    kill_after = random.Random(trial).randint(1, 60)
    calls = run_dir / "calls.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if calls.exists() and calls.read_bytes().count(b"\n") >= kill_after:
            break
        time.sleep(0.005)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    before = {e["episode_id"] for e in lines(run_dir / "episodes.jsonl")} if (run_dir / "episodes.jsonl").exists() else set()
    assert len(before) < 6  # killed mid-run: something is left to resume

    resumed = cli(args + ["run.resume=true"], tmp_path)
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err[-2000:]
    episodes = lines(run_dir / "episodes.jsonl")
    ids = [e["episode_id"] for e in episodes]
    assert len(ids) == 6 and len(set(ids)) == 6
    assert before <= set(ids)
    calls = lines(run_dir / "calls.jsonl")
    attempts = {e["episode_id"]: e["attempt_id"] for e in episodes}
    assert all(c["attempt_id"] == attempts[c["episode_id"]] for c in calls)  # no call of a lost attempt
    for e in episodes:  # each episode's accounting matches its calls exactly once
        assert e["tokens"]["calls"] == sum(1 for c in calls if c["episode_id"] == e["episode_id"])
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["episodes"] == 6


def test_api_key_never_reaches_any_output_file(tmp_path, embedded_data):
    key, vllm_key = "sk-test-SECRET-0123456789abcdef", "vllm-SECRET-fedcba9876543210"
    server = subprocess.Popen([sys.executable, "-m", "navharness.serve", "--port", "0"], stdout=subprocess.PIPE, text=True)
    try:
        url = server.stdout.readline().rsplit(" ", 1)[-1].strip()
        run_dir = tmp_path / "run"
        proc = cli(["backbone=vllm", "backbone.model=hosted_vllm/heuristic", f"backbone.api_base={url}", "logger=wandb",
                    "run.episodes=2", "run.max_interactions=4", "run.progress=false", f"env.data_dir={embedded_data}",
                    f"hydra.run.dir={run_dir}", *SMALL_EMBEDDED], tmp_path,
                   env={"OPENAI_API_KEY": key, "HOSTED_VLLM_API_KEY": vllm_key, "WANDB_MODE": "offline"})
        out, err = proc.communicate(timeout=300)
    finally:
        server.terminate()
        server.wait(timeout=10)
    assert proc.returncode == 0, err[-2000:]
    assert len(lines(run_dir / "episodes.jsonl")) == 2
    files = [p for p in run_dir.rglob("*") if p.is_file()]
    assert any(".hydra" in p.parts for p in files) and any("wandb" in p.parts for p in files)
    for path in files:
        data = path.read_bytes()
        assert key.encode() not in data and vllm_key.encode() not in data, path
    assert key not in out + err and vllm_key not in out + err
