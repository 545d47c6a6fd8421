"""The files of a run dir, written so that a crash loses nothing and resume duplicates nothing.

- `episodes.jsonl`: one line per finished episode, appended, flushed and fsynced at once.
  A finished line is the commit point of an episode.
- `calls.jsonl`: one line per model call, appended as it happens. On resume, the calls of
  episodes that never committed are dropped (matched by episode_id and attempt_id).
- `traces/EPISODE.json` (+ `traces/EPISODE/frame_NNNN.jpg`): written just before the commit.
- `summary.json`: means over the committed episodes, rewritten at the end of a run.

A torn last line (the process died mid-write) is detected and cut off.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from navharness.registry import ConfigError
from navharness.recorder import to_jsonable


def read_jsonl(path: str | Path, repair: bool = False) -> list[dict[str, Any]]:
    """Records of a JSONL file. A torn last line is dropped (and cut from the file if `repair`)."""
    path = Path(path)
    if not path.exists():
        return []
    data = path.read_bytes()
    records, offset = [], 0
    lines = data.split(b"\n")
    for i, line in enumerate(lines):
        if line.strip():
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                if any(rest.strip() for rest in lines[i + 1 :]):
                    raise ConfigError(f"{path} line {i + 1} is corrupt; fix or remove it before resuming") from None
                if repair:
                    with open(path, "r+b") as f:
                        f.truncate(offset)
                break
        offset += len(line) + 1
    if repair and data and not data.endswith(b"\n") and offset >= len(data):
        with open(path, "ab") as f:  # a complete last record without its newline
            f.write(b"\n")
    return records


class RunFiles:
    def __init__(self, out_dir: str | Path):
        self.dir = Path(out_dir)
        self.episodes_path = self.dir / "episodes.jsonl"
        self.calls_path = self.dir / "calls.jsonl"
        self.summary_path = self.dir / "summary.json"
        self.traces_dir = self.dir / "traces"
        self._episodes = None
        self._calls = None

    def open(self, resume: bool) -> dict[str, dict[str, Any]]:
        """Prepare the files; returns the episodes already committed (empty unless resuming)."""
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            self.traces_dir.mkdir(exist_ok=True)
            probe = self.dir / ".write_test"
            probe.write_text("")
            probe.unlink()
        except OSError as err:
            raise ConfigError(f"cannot write to the output dir {self.dir}: {err.strerror}") from None
        done: dict[str, dict[str, Any]] = {}
        existing = read_jsonl(self.episodes_path, repair=resume)
        if existing and not resume:
            raise ConfigError(f"{self.dir} already holds {len(existing)} episode results; "
                              "pass run.resume=true to continue it, or choose another hydra.run.dir")
        for record in existing:
            done[str(record["episode_id"])] = record  # a later line for the same id wins
        if resume:
            self._drop_uncommitted_calls(done)
        self._episodes = open(self.episodes_path, "a", encoding="utf-8")
        self._calls = open(self.calls_path, "a", encoding="utf-8")
        return done

    def _drop_uncommitted_calls(self, done: dict[str, dict[str, Any]]) -> None:
        committed = {(eid, r.get("attempt_id")) for eid, r in done.items()}
        calls = read_jsonl(self.calls_path)
        keep = [c for c in calls if (str(c.get("episode_id")), c.get("attempt_id")) in committed]
        if len(keep) != len(calls) or (self.calls_path.exists() and not self.calls_path.read_bytes().endswith(b"\n")):
            tmp = self.calls_path.with_suffix(".jsonl.tmp")
            tmp.write_text("".join(json.dumps(c) + "\n" for c in keep), encoding="utf-8")
            os.replace(tmp, self.calls_path)

    def write_call(self, record: dict[str, Any]) -> None:
        self._calls.write(json.dumps(record) + "\n")
        self._calls.flush()

    def commit_episode(self, record: dict[str, Any]) -> None:
        self._episodes.write(json.dumps(to_jsonable(record)) + "\n")
        self._episodes.flush()
        os.fsync(self._episodes.fileno())

    def write_trace(self, episode_id: str, trace: dict[str, Any], frames=None) -> None:
        if frames is not None:
            frame_dir = self.traces_dir / str(episode_id)
            frame_dir.mkdir(exist_ok=True)
            for frame in frames.frames:
                (frame_dir / f"frame_{frame.index:04d}.jpg").write_bytes(frame.jpeg)
        path = self.traces_dir / f"{episode_id}.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(to_jsonable(trace)), encoding="utf-8")
        os.replace(tmp, path)

    def write_summary(self, summary: dict[str, Any]) -> None:
        tmp = self.summary_path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(to_jsonable(summary), indent=2), encoding="utf-8")
        os.replace(tmp, self.summary_path)

    def episodes(self) -> list[dict[str, Any]]:
        """Committed records, one per episode id (the latest wins)."""
        return list({str(r["episode_id"]): r for r in read_jsonl(self.episodes_path)}.values())

    def close(self) -> None:
        for f in (self._episodes, self._calls):
            if f is not None:
                f.close()
