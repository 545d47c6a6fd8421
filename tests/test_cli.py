"""Bad input: a clear one-line error before any model call, a non-zero exit, no traceback."""

from __future__ import annotations

import gzip
import json
import subprocess
import sys

import pytest

from navharness.cli import run
from navharness.registry import ConfigError

from conftest import SMALL_EMBEDDED, compose_config


@pytest.fixture
def small(embedded_data):
    return SMALL_EMBEDDED + [f"env.data_dir={embedded_data}", "run.progress=false"]


# In-process cases: composed like the CLI, failing in validation or plugin construction.
BAD = [
    (["run.episodes=ten"], "run: .*episodes"),
    (["run.concurrency=0"], "run.concurrency must be at least 1"),
    (["run.max_interactions=-1"], "run.max_interactions must be at least 1"),
    (["run.episodes=0"], "run.episodes must be at least 1"),
    (["memory=truncate", "memory.keep_last=lots"], "keep_last"),
    (["memory=truncate", "memory.keep_last=0"], "keep_last must be at least 1"),
    (["verifier=vote", "verifier.samples=0"], "samples must be at least 1"),
    (["harness.max_batch=abc"], "max_batch"),
    (["harness.goal_mode=sometimes"], "goal_mode must be adaptive or fixed"),
    (["harness=single_agent", "harness.tool_mode=maybe"], "tool_mode must be auto, tools or json"),
    (["harness=single_agent", "memory=goal"], "memory=none or memory=truncate"),
    (["memory=truncate", "memory.compact=true"], "memory.compact=true is for harness=single_agent"),
    (["env.kind=xyz"], "env.kind"),
    (["env.split=nosuch"], "env.split"),
    (["run.episode_ids=[nope-1,nope-2]"], "unknown episode ids: nope-1, nope-2"),
    (["env=r2r_ce"], "habitat"),
    (["backbone=openai"], "OPENAI_API_KEY"),
    (["backbone=anthropic"], "ANTHROPIC_API_KEY"),
]


@pytest.mark.parametrize("overrides,message", BAD, ids=[" ".join(o) for o, _ in BAD])
def test_bad_input_is_one_clear_line(overrides, message, small, tmp_path, monkeypatch):
    for key in ("OPENAI_API_KEY", "ANTHROPIC_API_KEY"):
        monkeypatch.delenv(key, raising=False)
    base = ["run.progress=false"] if "env=r2r_ce" in overrides else small  # the small keys are the embedded env's
    cfg = compose_config(base + overrides)
    with pytest.raises(ConfigError, match=message) as err:
        run(cfg, str(tmp_path / "out"))
    assert "\n" not in str(err.value)
    assert not (tmp_path / "out" / "calls.jsonl").exists() or (tmp_path / "out" / "calls.jsonl").read_text() == ""


def test_corrupt_and_empty_dataset_files(small, tmp_path):
    data = tmp_path / "data"
    cfg = compose_config(small[:-2] + [f"env.data_dir={data}", "harness=forward"])
    run(cfg, str(tmp_path / "first"))  # generates the split into data/
    split = next(data.rglob("val_unseen.json.gz"))
    split.write_bytes(b"not gzip")
    with pytest.raises(ConfigError, match="val_unseen.json.gz"):
        run(cfg, str(tmp_path / "corrupt"))
    split.write_bytes(gzip.compress(json.dumps({"episodes": []}).encode()))
    with pytest.raises(ConfigError, match="no episodes"):
        run(cfg, str(tmp_path / "empty"))


def test_unwritable_output_dir(small, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(ConfigError, match="cannot write to the output dir"):
        run(compose_config(small + ["harness=forward"]), str(blocker / "out"))


def test_cli_errors_exit_non_zero_without_traceback(tmp_path, embedded_data):
    cases = [
        (["memory=gaol"], "goal"),
        (["backbone=gtp"], "heuristic"),
        (["run.episdes=2"], "episdes"),
        (["run.episodes=ten"], "episodes"),
        (["backbone.api_key=sk-should-not-be-here"], "environment variables only"),
    ]
    procs = [(subprocess.Popen([sys.executable, "-m", "navharness.cli", *args, f"env.data_dir={embedded_data}", *SMALL_EMBEDDED],
                               cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True), word)
             for args, word in cases]
    for proc, word in procs:
        out, err = proc.communicate(timeout=120)
        assert proc.returncode != 0, (out, err)
        assert "Traceback" not in err and word in err, err
