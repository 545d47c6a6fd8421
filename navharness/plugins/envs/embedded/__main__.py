"""python -m navharness.plugins.envs.embedded {generate,topdown,baselines} ...

  generate   write VLN-CE splits: DIR/{split}/{split}.json.gz, {split}_gt.json.gz, houses.json.gz
  topdown    draw an episode's map (reference path, oracle or ground-truth path) as PNG
  baselines  oracle / random / forward SR, SPL, ... on the first N episodes (no runner needed)
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
import zlib

from navharness.plugins.envs.embedded.episodes import SPLIT_HOUSES, GenerationParams, split_files, summarize, write_split


def _env_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--kind", choices=["r2r", "rxr"], default="r2r")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--houses", type=int, default=10, help="houses per split")
    p.add_argument("--episodes-per-house", type=int, default=10)
    p.add_argument("--turn-degrees", type=float, default=15.0)
    p.add_argument("--forward-meters", type=float, default=0.25)
    p.add_argument("--success-distance", type=float, default=3.0)


def _params(a: argparse.Namespace) -> GenerationParams:
    return GenerationParams(a.kind, a.seed, a.houses, a.episodes_per_house, a.forward_meters, a.turn_degrees, a.success_distance)


def _generate(a: argparse.Namespace) -> int:
    params = _params(a)
    for split in a.splits:
        if split_files(a.out, split)["episodes"].exists() and not a.force:
            print(f"{split}: already there (use --force to regenerate)")
            continue
        if a.force:
            import shutil

            shutil.rmtree(f"{a.out}/{split}", ignore_errors=True)
        t = time.perf_counter()
        write_split(a.out, params, split)
        from navharness import vlnce

        stats = summarize(vlnce.load_episodes(split_files(a.out, split)["episodes"]))
        print(f"{split}: {json.dumps(stats)} in {time.perf_counter() - t:.1f}s")
    return 0


def _open_env(a: argparse.Namespace, width: int = 64, height: int = 48):
    from navharness.plugins.envs.embedded.environment import EmbeddedEnvConfig, EmbeddedEnvironment

    p = _params(a)
    cfg = EmbeddedEnvConfig(kind=p.kind, split=a.split, num_houses=p.num_houses, episodes_per_house=p.episodes_per_house,
                            seed=p.seed, width=width, height=height, turn_degrees=p.turn_degrees,
                            forward_meters=p.forward_meters, success_distance=p.success_distance, data_dir=a.data_dir)
    return EmbeddedEnvironment(cfg)


def _topdown(a: argparse.Namespace) -> int:
    from navharness.plugins.envs.embedded.topdown import render_topdown

    env = _open_env(a)
    episode = next((e for e in env.episodes() if e.episode_id == a.episode), None)
    if episode is None:
        print(f"no episode {a.episode} in {a.split}", file=sys.stderr)
        return 2
    ep_env = env.open(episode)
    ep_env.reset()
    while not ep_env.step([ep_env.oracle_action()])[1].terminated:
        pass  # the oracle's path is drawn as the agent path
    render_topdown(ep_env, path=a.out)
    print(f"{a.out}: episode {episode.episode_id} ({episode.scene_id}): {episode.instruction}")
    env.close()
    return 0


async def _run_baseline(env, name: str, episodes, seed: int) -> list[dict]:
    from navharness import registry
    from navharness.harness import AsyncEpisodeEnv, EpisodeContext
    from navharness.recorder import EpisodeRecorder

    harness = registry.build("harness", {"name": name})
    out = []
    for e in episodes:
        ep_env = env.open(e)
        ctx = EpisodeContext(e, AsyncEpisodeEnv(ep_env, None), None, EpisodeRecorder(e.episode_id, "baseline"),
                             max_interactions=500, seed=zlib.crc32(f"{seed}:{e.episode_id}".encode()))
        result = await harness.run(ctx)
        m = ep_env.evaluate()
        m["decisions"] = result.decisions
        out.append(m)
        ep_env.close()
    return out


def baseline_metrics(env, names=("oracle", "random", "forward"), episodes: int = 20, seed: int = 0) -> dict[str, dict]:
    """Mean VLN-CE metrics of the model-free harnesses on the first `episodes` episodes."""
    from navharness.metrics import aggregate

    eps = env.episodes()[:episodes]
    result = {}
    for name in names:
        records = asyncio.run(_run_baseline(env, name, eps, zlib.crc32(f"{seed}:{name}".encode())))
        result[name] = {k: round(v, 3) for k, v in aggregate(records).items()}
    return result


def _baselines(a: argparse.Namespace) -> int:
    env = _open_env(a, a.width, a.height)
    t = time.perf_counter()
    res = baseline_metrics(env, a.harness, a.episodes, a.seed)
    for name, m in res.items():
        print(f"{name:8s} " + " ".join(f"{k}={v}" for k, v in m.items()))
    print(f"({a.episodes} {a.kind} {a.split} episodes, {time.perf_counter() - t:.1f}s)")
    env.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m navharness.plugins.envs.embedded", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("generate", help="write VLN-CE episode splits")
    g.add_argument("--out", required=True)
    g.add_argument("--splits", nargs="+", default=["val_seen", "val_unseen"], choices=list(SPLIT_HOUSES))
    g.add_argument("--force", action="store_true")
    _env_args(g)
    t = sub.add_parser("topdown", help="PNG map of one episode with the oracle's path")
    t.add_argument("--episode", default="1")
    t.add_argument("--split", default="val_unseen", choices=list(SPLIT_HOUSES))
    t.add_argument("--data-dir", default=None)
    t.add_argument("--out", default="topdown.png")
    _env_args(t)
    b = sub.add_parser("baselines", help="oracle/random/forward metrics through the env and navharness.metrics")
    b.add_argument("--episodes", type=int, default=20)
    b.add_argument("--split", default="val_unseen", choices=list(SPLIT_HOUSES))
    b.add_argument("--data-dir", default=None)
    b.add_argument("--harness", nargs="+", default=["oracle", "random", "forward"])
    b.add_argument("--width", type=int, default=64)
    b.add_argument("--height", type=int, default=48)
    _env_args(b)
    a = ap.parse_args(argv)
    if a.cmd == "generate":
        return _generate(a)
    if a.cmd == "topdown":
        return _topdown(a)
    return _baselines(a)


if __name__ == "__main__":
    sys.exit(main())
