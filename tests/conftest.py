"""Shared test helpers: compose the app's config exactly as the CLI does, small and fast."""

from __future__ import annotations

import os

import pytest
from hydra import compose, initialize_config_module

os.environ.setdefault("WANDB_MODE", "offline")
os.environ.setdefault("WANDB_SILENT", "true")

# Small frames and few houses keep the embedded benchmark fast in tests.
SMALL_EMBEDDED = ["env.width=64", "env.height=48", "env.num_houses=2", "env.episodes_per_house=3"]


def compose_config(overrides: list[str]):
    from navharness.cli import _register_experiments

    _register_experiments()
    with initialize_config_module(config_module="navharness.conf", version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


@pytest.fixture(scope="session")
def embedded_data(tmp_path_factory):
    """One small generated split shared by the tests (generation is the slow part)."""
    return str(tmp_path_factory.mktemp("embedded"))
