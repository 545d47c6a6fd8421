"""`navharness`: the Hydra app that composes env, backbone, memory, verifier, harness, logger.

Bad input ends the job with one line on stderr and exit code 2, before any model call.
"""

from __future__ import annotations

import asyncio
import sys
from importlib.resources import files
from pathlib import Path

import hydra
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from navharness import registry
from navharness.registry import ConfigError
from navharness.secrets import SECRET_KEY, redact



def _register_experiments() -> None:
    """experiments/*.yaml become the `+experiment=NAME` group (they install as navharness.conf.experiment)."""
    store = ConfigStore.instance()
    for entry in files("navharness.conf.experiment").iterdir():
        if entry.name.endswith(".yaml"):
            store.store(group="experiment", name=entry.name[: -len(".yaml")], package="_global_",
                        node=OmegaConf.create(entry.read_text()))


def _fail(message: str) -> None:
    print(f"navharness: error: {message}", file=sys.stderr)
    sys.exit(2)


def run(cfg: DictConfig, out_dir: str, job_name: str = "default", group: str | None = None) -> dict:
    """One job: validate everything, then run it. Bad input raises ConfigError before any model call."""
    from navharness.runner import run_job, validate  # after Hydra: keep `--help` fast

    plugins = validate(cfg)
    logger = registry.build("logger", cfg.logger, out_dir=out_dir, config=_public_config(cfg), job_name=job_name, group=group)
    try:
        return asyncio.run(run_job(cfg, out_dir, plugins, logger))
    finally:
        logger.close()


@hydra.main(version_base="1.3", config_path="pkg://navharness.conf", config_name="config")
def app(cfg: DictConfig) -> dict | None:
    from navharness.progress import format_summary

    hc = HydraConfig.get()
    out_dir = hc.runtime.output_dir
    try:
        summary = run(cfg, out_dir, job_name=hc.job.override_dirname or "default",
                      group=hc.sweep.dir if hc.mode == RunMode.MULTIRUN else None)
    except ConfigError as err:
        _fail(str(err))
    print(format_summary(summary))
    print(f"results: {Path(out_dir) / 'summary.json'}")
    return summary


def _public_config(cfg: DictConfig) -> dict:
    """The resolved config for loggers, redacted (keys come from env vars and should never be here)."""
    return redact(OmegaConf.to_container(cfg, resolve=True))


def _resume_dir(argv: list[str]) -> list[str]:
    """`run.resume=true` without an explicit dir continues the newest run with the same overrides."""
    if not any(a.lower() == "run.resume=true" for a in argv) or any(a.startswith(("hydra.run.dir=", "hydra.sweep.dir=")) for a in argv):
        return argv
    multirun = "-m" in argv or "--multirun" in argv
    wanted = sorted(a for a in argv if "=" in a and not a.lower().startswith(("run.resume=", "-")))
    root = Path("multirun" if multirun else "outputs")
    candidates = sorted(root.glob("*/*/.hydra/overrides.yaml" if not multirun else "*/*/multirun.yaml"), reverse=True)
    for path in candidates:
        if multirun:
            overrides = OmegaConf.load(path).hydra.overrides.task
        else:
            overrides = OmegaConf.load(path)
        if sorted(o for o in overrides if not str(o).lower().startswith("run.resume=")) == wanted:
            run_dir = path.parent.parent if not multirun else path.parent
            key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
            print(f"navharness: resuming {run_dir}", file=sys.stderr)
            return argv + [f"{key}={run_dir}"]
    return argv


def _refuse_secrets(argv: list[str]) -> None:
    """Hydra saves every override in .hydra/: a key given on the command line would land on disk."""
    for arg in argv:
        key, eq, value = arg.lstrip("+~").partition("=")
        if eq and value and SECRET_KEY.search(key.split(".")[-1]):
            _fail(f"{key}: API keys are read from environment variables only (e.g. OPENAI_API_KEY), never from overrides")


def _precheck(argv: list[str]) -> None:
    """Compose the config once per swept value before Hydra starts, so a typo is one line, not a page.

    Hydra's own errors list the search path and span many lines; here the same failures become
    `navharness: error: ...` with the valid choices, and exit code 2.
    """
    from hydra import compose, initialize_config_module
    from hydra.errors import HydraException, MissingConfigException

    overrides = [a for a in argv if "=" in a and not a.startswith(("-", "hydra.", "hydra/"))]
    multirun = "-m" in argv or "--multirun" in argv or any(a.startswith("+experiment=") for a in argv)
    swept = {i: a.split("=", 1) for i, a in enumerate(overrides)
             if multirun and "," in a and "(" not in a and "[" not in a}
    combos = [[a if i not in swept else f"{swept[i][0]}={swept[i][1].split(',')[0]}" for i, a in enumerate(overrides)]]
    for i, (key, values) in swept.items():
        for value in values.split(",")[1:]:
            combos.append([f"{key}={value}" if j == i else a for j, a in enumerate(combos[0])])
    try:
        with initialize_config_module(config_module="navharness.conf", version_base="1.3"):
            for combo in combos:
                compose(config_name="config", overrides=combo)
    except MissingConfigException as err:
        group, _, name = (err.missing_cfg_file or "").rpartition("/")
        if err.options:
            _fail(f"{group}={name}: no such choice; valid choices: {', '.join(sorted(err.options))}")
        _fail(str(err).splitlines()[0])
    except (HydraException, ValueError) as err:
        lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
        if "is not in struct" in str(err.__cause__) and lines[0].startswith("Could not override '"):
            _fail(f"{lines[0].split(chr(39))[1]}: no such config key (add a new one with +KEY=VALUE)")
        keep = [ln for ln in lines if not ln.startswith(("full_key", "object_type", "Config search path", "provider="))]
        _fail("; ".join(keep[:3]) or type(err).__name__)


def main() -> None:
    _refuse_secrets(sys.argv[1:])
    _register_experiments()
    _precheck(sys.argv[1:])
    sys.argv = [sys.argv[0]] + _resume_dir(sys.argv[1:])
    app()


if __name__ == "__main__":
    main()
