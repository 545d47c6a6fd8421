"""`navharness`: the Hydra app that composes env, backbone, memory, verifier, harness, logger.

Bad input ends the job with one line on stderr and exit code 2, before any model call.
"""

from __future__ import annotations

import asyncio
import logging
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

log = logging.getLogger("navharness")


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


@hydra.main(version_base="1.3", config_path="pkg://navharness.conf", config_name="config")
def app(cfg: DictConfig) -> dict | None:
    from navharness.runner import run_job, validate  # after Hydra: keep `--help` fast
    from navharness.progress import format_summary

    out_dir = HydraConfig.get().runtime.output_dir
    logger = None
    try:
        plugins = validate(cfg)
        hc = HydraConfig.get()
        logger = registry.build("logger", cfg.logger, out_dir=out_dir, config=_public_config(cfg),
                                job_name=hc.job.override_dirname or "default",
                                group=hc.sweep.dir if hc.mode == RunMode.MULTIRUN else None)
        summary = asyncio.run(run_job(cfg, out_dir, plugins, logger))
    except ConfigError as err:
        _fail(str(err))
    finally:
        if logger is not None:
            logger.close()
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


def main() -> None:
    _refuse_secrets(sys.argv[1:])
    _register_experiments()
    sys.argv = [sys.argv[0]] + _resume_dir(sys.argv[1:])
    app()


if __name__ == "__main__":
    main()
