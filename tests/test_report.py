"""Report tool, W&B logger and viewer: a real sweep through the CLI, then navharness-report on it."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from navharness.report import find_runs, markdown, report, swept_keys, table_rows, TABLE2, total_ratios

from conftest import SMALL_EMBEDDED


@pytest.fixture(scope="module")
def sweep(tmp_path_factory, embedded_data):
    """`navharness -m logger=wandb memory=none,goal run.episodes=2`, offline, small frames."""
    root = tmp_path_factory.mktemp("sweep")
    sweep_dir = root / "multirun"
    proc = subprocess.run(
        [sys.executable, "-m", "navharness.cli", "-m", "logger=wandb", "memory=none,goal", "run.episodes=2",
         "run.max_interactions=8", "run.progress=false", f"env.data_dir={embedded_data}", f"hydra.sweep.dir={sweep_dir}",
         *SMALL_EMBEDDED],
        cwd=root, capture_output=True, text=True, timeout=600, env={**os.environ, "WANDB_MODE": "offline"})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return sweep_dir


def test_each_job_has_its_summary_and_offline_wandb_run(sweep):
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert len(jobs) == 2
    for job in jobs:
        assert json.loads((job / "summary.json").read_text())["episodes"] == 2
        runs = list((job / "wandb").glob("offline-run-*"))
        assert len(runs) == 1 and any(runs[0].rglob("*.wandb"))  # one W&B run per job, inside the job dir
        logged = [p.name for p in runs[0].rglob("*.png")]  # the context plot and trajectories went to W&B
        assert any(n.startswith("context_evolution") for n in logged) and any(n.startswith("trajectory_") for n in logged)


def test_report_writes_tables_figures_and_viewer(sweep, tmp_path):
    written = report(sweep, tmp_path)
    table1 = (tmp_path / "table1_navigation.md").read_text()
    table2 = (tmp_path / "table2_efficiency.md").read_text()
    assert "| Config | Episodes | NE | OSR | SR | SPL | nDTW |" in table1
    assert "memory=none" in table1 and "memory=goal" in table1  # rows labelled by the swept override
    assert "Total ratio" in table2 and "\\begin{tabular}" in (tmp_path / "table2_efficiency.tex").read_text()
    for name in ("context_evolution.png", "ablation.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert any("trajectory_" in p for p in written["figures"])
    assert len(written["viewers"]) == 2 and all(Path(v).exists() for v in written["viewers"])


def test_total_ratio_compares_goal_with_its_off_twin(sweep):
    runs = find_runs(sweep)
    ratios = total_ratios(runs)
    goal = next(r for r in runs if r.overrides.get("memory") == "goal")
    off = next(r for r in runs if r.overrides.get("memory") == "none")
    assert ratios[goal.path] == pytest.approx(100 * goal.value("total_tokens") / off.value("total_tokens"))
    header, rows = table_rows(runs, TABLE2)
    assert swept_keys(runs) == ["memory"]
    assert f"{ratios[goal.path]:.1f}%" in markdown(header, rows)


@pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_viewer_loads_in_headless_chromium(sweep, tmp_path):
    written = report(sweep, tmp_path)
    viewer = Path(written["viewers"][0]).resolve()
    dom = subprocess.run(
        ["chromium", "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={tmp_path / 'profile'}",
         "--allow-file-access-from-files", "--virtual-time-budget=3000", "--dump-dom", viewer.as_uri()],
        capture_output=True, text=True, timeout=120).stdout
    assert 'data-ready="true"' in dom  # the script ran to the end without an error
    assert "episode" in dom and "call 1 of" in dom  # an episode was selected and its first call shown
