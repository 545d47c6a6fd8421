"""logger=wandb: one W&B run per Hydra job, grouped by sweep, named by its overrides.

The run's files live inside the job's output dir. Without an API key (and without an
explicit WANDB_MODE) the run is offline: W&B never blocks a run and never fails one; any
W&B error is logged and the logger goes quiet. The run is finished at job end, so a
multirun in one process starts each job with a fresh W&B run.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional

from navharness.registry import register

log = logging.getLogger(__name__)

EPISODE_COLUMNS = ["episode_id", "status", "ne", "osr", "sr", "spl", "ndtw", "sdtw", "pl", "steps", "decisions",
                   "input_tokens", "cached_tokens", "total_tokens", "cost", "end_reason"]


@dataclass
class WandbConfig:
    name: str = "wandb"
    project: str = "navharness"
    entity: Optional[str] = None
    mode: Optional[str] = None  # online | offline | disabled; null: offline unless an API key is set
    tags: Optional[list[str]] = None
    init_timeout_s: float = 30.0


@register("logger", "wandb", config=WandbConfig)
class WandbLogger:
    def __init__(self, cfg: WandbConfig, out_dir: str = ".", config: dict | None = None, job_name: str = "default", group: str | None = None):
        self.cfg = cfg
        self.out_dir = Path(out_dir)
        self.rows: list[list[Any]] = []
        self.run = None
        mode = cfg.mode or os.environ.get("WANDB_MODE") or ("online" if os.environ.get("WANDB_API_KEY") else "offline")
        try:
            import wandb

            self._wandb = wandb
            self.run = wandb.init(
                project=cfg.project, entity=cfg.entity, mode=mode, dir=str(out_dir), config=config or {},
                group=group or Path(out_dir).resolve().parent.name, name=job_name, tags=cfg.tags, reinit="finish_previous",
                settings=wandb.Settings(init_timeout=cfg.init_timeout_s, silent=True, console="off"),
            )
        except Exception as err:  # noqa: BLE001 - W&B must never fail a run
            log.warning("W&B disabled for this job: %s", err)

    def _safely(self, action) -> None:
        """Run `action(run)`; the first W&B failure turns the logger off instead of failing the job."""
        if self.run is None:
            return
        try:
            action(self.run)
        except Exception as err:  # noqa: BLE001
            log.warning("W&B logging failed, continuing without it: %s", err)
            self.run = None

    def log_episode(self, record: dict) -> None:
        tokens = record.get("tokens", {})
        row = {**record, **{k: tokens.get(k) for k in ("input_tokens", "cached_tokens", "total_tokens", "cost")}}
        self.rows.append([row.get(c) for c in EPISODE_COLUMNS])
        metrics = {f"episode/{k}": row[k] for k in ("sr", "spl", "ndtw", "ne", "total_tokens") if isinstance(row.get(k), (int, float))}
        self._safely(lambda run: run.log(metrics))

    def log_summary(self, summary: dict) -> None:
        def flat(prefix: str, d: dict) -> dict:
            out = {}
            for k, v in d.items():
                if isinstance(v, dict):
                    out.update(flat(f"{prefix}{k}/", v))
                elif isinstance(v, (int, float)):
                    out[f"{prefix}{k}"] = v
            return out

        self._safely(lambda run: run.summary.update(flat("", summary)))
        self._safely(lambda run: run.log({"episodes": self._wandb.Table(columns=EPISODE_COLUMNS, data=self.rows)}))
        self._safely(lambda run: self.log_images(self._figures()))

    def _figures(self) -> dict[str, str]:
        """The context-evolution plot and a few top-down trajectories of this job, as report draws them."""
        from navharness.report import find_runs, plot_context, plot_trajectories

        out = self.out_dir / "figures"
        out.mkdir(exist_ok=True)
        runs = find_runs(self.out_dir)
        paths = [plot_context(runs, out)] + plot_trajectories(runs[0], out, limit=4)
        return {f"figures/{p.stem}": str(p) for p in paths if p is not None}

    def log_images(self, images: dict[str, str]) -> None:
        """PNG figures by name (the report tool's context-evolution plot, trajectories)."""
        self._safely(lambda run: run.log({k: self._wandb.Image(v) for k, v in images.items()}))

    def close(self) -> None:
        self._safely(lambda run: run.finish())
        self.run = None
