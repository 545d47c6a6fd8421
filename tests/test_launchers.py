"""Sweeps through Hydra's launchers: submitit_local (the cluster path, run locally) and joblib."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import SMALL_EMBEDDED


@pytest.mark.parametrize("launcher", ["submitit_local", "joblib"])
def test_launcher_runs_every_job_to_its_own_summary(launcher, tmp_path, embedded_data):
    sweep = tmp_path / "sweep"
    extra = ["hydra.launcher.timeout_min=5"] if launcher == "submitit_local" else ["hydra.launcher.n_jobs=2"]
    proc = subprocess.run(
        [sys.executable, "-m", "navharness.cli", "-m", f"hydra/launcher={launcher}", *extra, "harness=forward",
         "memory=none,goal", "run.episodes=2", "run.progress=false", f"env.data_dir={embedded_data}",
         f"hydra.sweep.dir={sweep}", *SMALL_EMBEDDED],
        cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summaries = sorted(sweep.glob("*/summary.json"))
    assert len(summaries) == 2
    assert all(json.loads(p.read_text())["episodes"] == 2 for p in summaries)
