"""Runs the episodes of one Hydra job: concurrently, crash-safe, resumable.

Model calls are I/O-bound, so episodes run as asyncio tasks (`run.concurrency` at a time).
Environment work is not thread-safe (MiniWorld's GL context), so every env call of the job
runs on one dedicated thread; while one episode renders, the others keep waiting on their
model calls. One episode's failure is recorded as `status: error` and never stops the others.
"""

from __future__ import annotations

import asyncio
import time
import uuid
import zlib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from navharness import registry
from navharness.harness import AsyncEpisodeEnv, EpisodeContext
from navharness.metrics import aggregate
from navharness.progress import Progress
from navharness.recorder import EpisodeRecorder
from navharness.registry import ConfigError
from navharness.results import RunFiles

METRIC_KEYS = ("ne", "osr", "sr", "spl", "ndtw", "sdtw", "pl", "steps")
EFFICIENCY_KEYS = ("input_tokens", "cached_tokens", "output_tokens", "total_tokens", "cost",
                   "images_per_decision", "text_chars_per_decision", "decisions", "calls")


@dataclass
class RunConfig:
    episodes: Optional[int] = None  # the first N episodes of the split; null = all
    episode_ids: Optional[list[str]] = None  # an explicit subset, in this order
    concurrency: int = 4
    resume: bool = False
    seed: int = 0
    max_interactions: int = 60  # T: external decisions per episode
    save_frames: bool = True  # JPEG frames beside each trace (for the viewer)
    progress: bool = True


@dataclass
class Plugins:
    run: RunConfig
    configs: dict[str, Any]  # kind -> typed plugin config


def validate(cfg: DictConfig) -> Plugins:
    """Every check that can fail on user input, before anything is built or called."""
    try:
        run = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(RunConfig), cfg.run))
    except OmegaConfBaseException as err:
        raise ConfigError(f"run: {registry._one_line(err)}") from None
    if run.concurrency < 1:
        raise ConfigError("run.concurrency must be at least 1")
    if run.episodes is not None and run.episodes < 1:
        raise ConfigError("run.episodes must be at least 1 (or null for the whole split)")
    if run.max_interactions < 1:
        raise ConfigError("run.max_interactions must be at least 1")
    configs = {kind: registry.validate(kind, cfg[kind]) for kind in registry.KINDS}
    return Plugins(run, configs)


def select_episodes(all_episodes: list, run: RunConfig) -> list:
    if not all_episodes:
        raise ConfigError("the selected split has no episodes")
    if run.episode_ids:
        by_id = {str(e.episode_id): e for e in all_episodes}
        missing = [i for i in map(str, run.episode_ids) if i not in by_id]
        if missing:
            raise ConfigError(f"unknown episode ids: {', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''}")
        chosen = [by_id[str(i)] for i in run.episode_ids]
    else:
        chosen = list(all_episodes)
    return chosen[: run.episodes] if run.episodes is not None else chosen


def episode_seed(seed: int, episode_id: str) -> int:
    return zlib.crc32(f"{seed}:{episode_id}".encode())


def summarize(records: list[dict[str, Any]], extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Means over episodes. Rates are fractions in [0, 1]; NE and PL in metres.

    Navigation means cover every episode with metrics (an episode that errored still has
    the metrics of where it ended, and scores SR 0 without STOP). Efficiency means cover only
    episodes with a complete usage record; the count excluded is reported.
    """
    with_metrics = [r for r in records if r.get("metrics")]
    efficient = [r for r in records if r.get("status") == "ok" and r["tokens"].get("usage_complete")]
    summary: dict[str, Any] = {
        "episodes": len(records),
        "ok": sum(r.get("status") == "ok" for r in records),
        "errors": sum(r.get("status") != "ok" for r in records),
        **aggregate([{k: r["metrics"][k] for k in METRIC_KEYS if k in r["metrics"]} for r in with_metrics]),
        "efficiency": {
            "episodes": len(efficient),
            "excluded_incomplete_usage": sum(r.get("status") == "ok" for r in records) - len(efficient),
            **aggregate([{k: r["tokens"][k] for k in EFFICIENCY_KEYS} for r in efficient]),
        },
        "rates_are": "fractions in [0, 1]",
    }
    return {**summary, **(extra or {})}


async def run_job(cfg: DictConfig, out_dir: str, plugins: Plugins | None = None, logger=None) -> dict[str, Any]:
    plugins = plugins or validate(cfg)
    run = plugins.run
    files = RunFiles(out_dir)
    done = files.open(run.resume)
    env_thread = ThreadPoolExecutor(max_workers=1, thread_name_prefix="navharness-env")
    loop = asyncio.get_running_loop()
    environment = backbone = None
    try:
        environment = await loop.run_in_executor(env_thread, registry.build, "env", cfg.env)
        all_episodes = await loop.run_in_executor(env_thread, environment.episodes)
        episodes = select_episodes(all_episodes, run)
        if hasattr(environment, "warm_up"):
            await loop.run_in_executor(env_thread, environment.warm_up, [e for e in episodes if str(e.episode_id) not in done])
        backbone = registry.build("backbone", cfg.backbone)
        memory = registry.build("memory", cfg.memory)
        verifier = registry.build("verifier", cfg.verifier)
        harness = registry.build("harness", cfg.harness)
        if hasattr(harness, "check"):  # combinations a harness cannot run, before any episode
            harness.check(memory, verifier)
        selected = {str(e.episode_id) for e in episodes}
        todo = [e for e in episodes if str(e.episode_id) not in done]
        progress = Progress(len(episodes), [r for i, r in done.items() if i in selected], enabled=run.progress)
        semaphore = asyncio.Semaphore(run.concurrency)

        async def one(episode):
            async with semaphore:
                record = await run_episode(episode, environment, env_thread, backbone, memory, verifier, harness, run, files)
            files.commit_episode(record)
            progress.update(record)
            if logger is not None:
                logger.log_episode(record)

        await asyncio.gather(*(one(e) for e in todo))
        progress.close()
        records = [r for r in files.episodes() if str(r["episode_id"]) in selected]
        summary = summarize(records, {"choices": {k: cfg[k].get("name") for k in registry.KINDS}})
        files.write_summary(summary)
        if logger is not None:
            logger.log_summary(summary)
        return summary
    finally:
        files.close()
        if backbone is not None:
            await backbone.aclose()
        if environment is not None:
            await loop.run_in_executor(env_thread, environment.close)
        env_thread.shutdown(wait=True)


async def run_episode(episode, environment, env_thread, backbone, memory, verifier, harness, run: RunConfig, files: RunFiles):
    loop = asyncio.get_running_loop()
    attempt_id = uuid.uuid4().hex[:12]
    recorder = EpisodeRecorder(str(episode.episode_id), attempt_id, files.write_call)
    started, started_at = time.perf_counter(), time.time()
    status, error, result, metrics, poses, env = "ok", None, None, {}, [], None
    ctx = None
    try:
        env = AsyncEpisodeEnv(await loop.run_in_executor(env_thread, environment.open, episode), env_thread)
        ctx = EpisodeContext(episode, env, backbone, recorder, run.max_interactions,
                             episode_seed(run.seed, str(episode.episode_id)), memory=memory, verifier=verifier)
        result = await harness.run(ctx)
    except Exception as err:  # noqa: BLE001 - one episode's failure must not stop the others
        status, error = "error", f"{type(err).__name__}: {str(err)[:500]}"
    if env is not None:
        try:
            metrics, poses = await env.finish()
        except Exception as err:  # noqa: BLE001
            status, error = "error", error or f"evaluate: {type(err).__name__}: {str(err)[:500]}"
    totals = recorder.totals()
    record = {
        "episode_id": str(episode.episode_id),
        "status": status,
        "error": error,
        "attempt_id": attempt_id,
        "metrics": metrics,
        **{k: metrics.get(k) for k in METRIC_KEYS},
        "decisions": result.decisions if result else totals["decisions"],
        "end_reason": result.end_reason if result else "error",
        "tokens": {k: v for k, v in totals.items() if k not in ("by_role", "input_per_decision")},
        "tokens_by_role": totals["by_role"],
        "input_per_decision": totals["input_per_decision"],
        "started_at": round(started_at, 3),  # unix time: episodes' overlap shows the concurrency achieved
        "duration_s": round(time.perf_counter() - started, 3),
    }
    trace = {
        "episode_id": str(episode.episode_id),
        "instruction": episode.instruction,
        "record": record,
        "events": recorder.trace,
        "poses": [{"position": list(p.position), "heading": p.heading} for p in poses],
    }
    frames = ctx.frames if (ctx is not None and run.save_frames) else None
    try:
        files.write_trace(str(episode.episode_id), trace, frames)
    except OSError as err:
        record["error"] = (record["error"] or "") + f" trace not written: {err.strerror}"
    return record
