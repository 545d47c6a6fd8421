"""`navharness-report DIR`: the paper's tables and figures, and an episode viewer, from run folders.

DIR is a run dir (with summary.json) or a multirun dir (one sub-dir per job). Rows are
labelled by the overrides that differ between jobs. Everything is written into DIR, or into
--out: tables (Markdown and LaTeX), PNG figures, and one self-contained HTML viewer per run.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from navharness.results import read_jsonl

TABLE1 = [("NE", "ne", "m"), ("OSR", "osr", "%"), ("SR", "sr", "%"), ("SPL", "spl", "%"), ("nDTW", "ndtw", "%")]
TABLE2 = [("SR", "sr", "%"), ("SPL", "spl", "%"), ("Cache", "cached_tokens", "k"), ("Input", "input_tokens", "k"),
          ("Total", "total_tokens", "k"), ("Image/Dec", "images_per_decision", "f"), ("Text/Dec", "text_chars_per_decision", "k"),
          ("Total ratio", "total_ratio", "ratio")]


@dataclass
class Run:
    path: Path
    overrides: dict[str, str]
    summary: dict[str, Any]
    config: dict[str, Any]

    def value(self, key: str) -> float | None:
        if key in self.summary and not isinstance(self.summary[key], dict):
            return self.summary[key]
        return self.summary.get("efficiency", {}).get(key)

    def episodes(self) -> list[dict[str, Any]]:
        return read_jsonl(self.path / "episodes.jsonl")


def find_runs(root: Path) -> list[Run]:
    paths = [root] if (root / "summary.json").exists() else sorted(p.parent for p in root.glob("*/summary.json"))
    runs = []
    for path in paths:
        hydra = path / ".hydra"
        overrides = OmegaConf.load(hydra / "overrides.yaml") if (hydra / "overrides.yaml").exists() else []
        config = OmegaConf.to_container(OmegaConf.load(hydra / "config.yaml")) if (hydra / "config.yaml").exists() else {}
        pairs = dict(str(o).lstrip("+~").split("=", 1) for o in overrides if "=" in str(o))
        runs.append(Run(path, pairs, json.loads((path / "summary.json").read_text()), config))
    return runs


def swept_keys(runs: list[Run]) -> list[str]:
    """Overrides whose value differs between runs (all of them for a single run)."""
    keys = sorted({k for r in runs for k in r.overrides if not k.startswith(("hydra.", "run.resume", "run.progress"))})
    if len(runs) == 1:
        return keys
    return [k for k in keys if len({r.overrides.get(k) for r in runs}) > 1]


def label(run: Run, keys: list[str]) -> str:
    choices = run.summary.get("choices", {})
    parts = [f"{k}={run.overrides.get(k, choices.get(k, '-'))}" for k in keys]
    return " ".join(parts) or run.path.name


def total_ratios(runs: list[Run]) -> dict[Path, float]:
    """Total ratio = 100 * mean T(Goal) / mean T(Off) for each NavHarness Goal run and its Off twin.

    Twins are runs whose overrides agree once the memory choice (memory=, variant=) is set aside.
    """
    def twin_key(run: Run) -> tuple:
        return tuple(sorted((k, v) for k, v in run.overrides.items() if k not in ("memory", "variant", "harness")))

    def is_(run: Run, memory: str) -> bool:
        choices = run.summary.get("choices", {})
        return choices.get("memory") == memory and choices.get("harness") == "navharness"

    off = {twin_key(r): r for r in runs if is_(r, "none")}
    ratios = {}
    for r in runs:
        match = off.get(twin_key(r))
        if is_(r, "goal") and match and match.value("total_tokens"):
            ratios[r.path] = 100.0 * (r.value("total_tokens") or 0.0) / match.value("total_tokens")
    return ratios


def _cell(value: float | None, unit: str) -> str:
    if value is None:
        return "-"
    if unit == "%":
        return f"{100 * value:.1f}"
    if unit == "k":
        return f"{value / 1000:.1f}"
    if unit == "ratio":
        return f"{value:.1f}%"
    return f"{value:.2f}"


def table_rows(runs: list[Run], columns) -> tuple[list[str], list[list[str]]]:
    keys = swept_keys(runs)
    ratios = total_ratios(runs)
    header = ["Config", "Episodes"] + [name for name, _, _ in columns]
    rows = []
    for run in runs:
        cells = [label(run, keys), str(run.summary.get("episodes", "-"))]
        for _, key, unit in columns:
            cells.append(_cell(ratios.get(run.path) if key == "total_ratio" else run.value(key), unit))
        rows.append(cells)
    return header, rows


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"


def latex(header: list[str], rows: list[list[str]], caption: str) -> str:
    esc = lambda s: s.replace("_", r"\_").replace("%", r"\%").replace("&", r"\&")  # noqa: E731
    lines = [r"\begin{table}[t]", r"\centering", rf"\caption{{{caption}}}", r"\begin{tabular}{l" + "r" * (len(header) - 1) + "}",
             r"\toprule", " & ".join(map(esc, header)) + r" \\", r"\midrule"]
    lines += [" & ".join(map(esc, r)) + r" \\" for r in rows]
    return "\n".join(lines + [r"\bottomrule", r"\end{tabular}", r"\end{table}"]) + "\n"


# -- figures ----------------------------------------------------------------------------------

def plot_context(runs: list[Run], out: Path) -> Path | None:
    """Input tokens per external decision for each run's longest episode; compression marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = swept_keys(runs)
    fig, ax = plt.subplots(figsize=(7, 4))
    drawn = False
    for run in runs:
        episodes = [e for e in run.episodes() if e.get("input_per_decision")]
        if not episodes:
            continue
        longest = max(episodes, key=lambda e: len(e["input_per_decision"]))
        series = longest["input_per_decision"]
        xs, ys = [d["decision"] for d in series], [d["input_tokens"] for d in series]
        line, = ax.plot(xs, ys, label=f"{label(run, keys)} (ep {longest['episode_id']})")
        for d in series:
            if d["after_compression"]:
                ax.axvline(d["decision"], color=line.get_color(), alpha=0.3, linestyle="--")
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlabel("external decision")
    ax.set_ylabel("input tokens")
    ax.set_title("Context evolution (dashed: compression before the decision)")
    ax.legend(fontsize=7)
    path = out / "context_evolution.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_ablation(runs: list[Run], out: Path) -> Path | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = swept_keys(runs)
    labels = [label(r, keys) for r in runs]
    fig, ax = plt.subplots(figsize=(max(5, 1.2 * len(runs)), 4))
    width = 0.38
    xs = range(len(runs))
    ax.bar([x - width / 2 for x in xs], [100 * (r.value("sr") or 0) for r in runs], width, label="SR")
    ax.bar([x + width / 2 for x in xs], [100 * (r.value("spl") or 0) for r in runs], width, label="SPL")
    ax.set_xticks(list(xs))
    ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("%")
    ax.set_title("Ablation")
    ax.legend()
    path = out / "ablation.png"
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_trajectories(run: Run, out: Path, limit: int = 6) -> list[Path]:
    """Top-down maps of the first episodes (embedded env only: habitat scenes have no map here)."""
    env_cfg = run.config.get("env", {})
    if env_cfg.get("name") != "embedded":
        return []
    from navharness import registry
    from navharness.plugins.envs.embedded.topdown import render_topdown

    env = registry.build("env", env_cfg)
    episodes = {str(e.episode_id): e for e in env.episodes()}
    paths = []
    for record in run.episodes()[:limit]:
        trace_path = run.path / "traces" / f"{record['episode_id']}.json"
        episode = episodes.get(str(record["episode_id"]))
        if episode is None or not trace_path.exists():
            continue
        trace = json.loads(trace_path.read_text())
        path = out / f"trajectory_{record['episode_id']}.png"
        render_topdown(env.houses[episode.scene_id], episode, [p["position"] for p in trace["poses"]], path=path)
        paths.append(path)
    env.close()
    return paths


# -- viewer -----------------------------------------------------------------------------------

VIEWER = Path(__file__).parent / "viewer.html"


def write_viewer(run: Run, out: Path) -> Path:
    """One HTML file per run; frames are referenced relative to it (traces/EPISODE/frame_N.jpg)."""
    episodes = []
    for record in run.episodes():
        trace_path = run.path / "traces" / f"{record['episode_id']}.json"
        if not trace_path.exists():
            continue
        trace = json.loads(trace_path.read_text())
        frame_dir = run.path / "traces" / str(record["episode_id"])
        frames = sorted(p.name for p in frame_dir.glob("frame_*.jpg")) if frame_dir.exists() else []
        prefix = _relative(frame_dir, out)
        episodes.append({
            "episode_id": record["episode_id"], "instruction": trace.get("instruction", ""), "record": record,
            "events": [_slim(e) for e in trace["events"]], "frames": [f"{prefix}/{f}" for f in frames],
        })
    data = json.dumps({"run": str(run.path.name), "summary": run.summary, "episodes": episodes})
    page = VIEWER.read_text().replace("/*DATA*/null", data.replace("</", "<\\/"))
    path = out / "viewer.html"
    path.write_text(page, encoding="utf-8")
    return path


def _relative(target: Path, start: Path) -> str:
    return os.path.relpath(target.resolve(), start.resolve())


def _slim(event: dict[str, Any]) -> dict[str, Any]:
    keep = ("kind", "role", "t", "attempt", "goal", "feedback", "memory", "frames", "parsed", "error", "input_tokens",
            "output_tokens", "cached_tokens", "route", "entries_replaced", "turns_replaced")
    return {k: event[k] for k in keep if k in event}


# -- entry point ------------------------------------------------------------------------------

def report(root: Path, out: Path | None = None) -> dict[str, Any]:
    runs = find_runs(root)
    if not runs:
        raise SystemExit(f"navharness-report: error: no run with a summary.json under {root}")
    out = out or root
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Any] = {}
    for name, columns, caption in (("table1_navigation", TABLE1, "Navigation performance"),
                                   ("table2_efficiency", TABLE2, "Navigation quality and context efficiency")):
        header, rows = table_rows(runs, columns)
        (out / f"{name}.md").write_text(markdown(header, rows))
        (out / f"{name}.tex").write_text(latex(header, rows, caption))
        written[name] = [str(out / f"{name}.md"), str(out / f"{name}.tex")]
    written["figures"] = [str(p) for p in (plot_context(runs, out), plot_ablation(runs, out)) if p]
    for run in runs:
        run_out = out if len(runs) == 1 else out / run.path.name  # a multirun: one folder per job
        run_out.mkdir(exist_ok=True)
        written["figures"] += [str(p) for p in plot_trajectories(run, run_out)]
        written.setdefault("viewers", []).append(str(write_viewer(run, run_out)))
    return written


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="navharness-report", description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path, help="a run dir or a multirun dir")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: DIR)")
    args = parser.parse_args(argv)
    if not args.dir.exists():
        print(f"navharness-report: error: {args.dir} does not exist", file=sys.stderr)
        sys.exit(2)
    written = report(args.dir, args.out)
    for kind, paths in written.items():
        for p in paths if isinstance(paths, list) else [paths]:
            print(f"{kind}: {p}")


if __name__ == "__main__":
    main()
