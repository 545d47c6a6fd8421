"""The plugin registry: (kind, name) -> factory and its structured config.

Built-in plugins register with the decorator when their module is imported; the module of
each built-in is listed in BUILTINS so it is imported only when chosen (a provider SDK or
habitat is never imported for a run that does not use it). Third-party packages add
plugins through the entry-point group ``navharness.plugins``: an entry point named
``KIND.NAME`` (e.g. ``backbone.mymodel``) pointing at the module or object that registers it.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, is_dataclass
from importlib.metadata import entry_points
from typing import Any, Callable

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

KINDS = ("backbone", "memory", "verifier", "env", "harness", "logger")
ENTRY_POINT_GROUP = "navharness.plugins"

# Built-in plugins by (kind, name) -> module that registers them when imported.
BUILTINS: dict[tuple[str, str], str] = {
    ("backbone", "heuristic"): "navharness.plugins.backbones.heuristic",
    ("backbone", "litellm"): "navharness.plugins.backbones.litellm",
    ("backbone", "scripted"): "navharness.plugins.backbones.scripted",
    ("memory", "none"): "navharness.plugins.memory.none",
    ("memory", "truncate"): "navharness.plugins.memory.truncate",
    ("memory", "goal"): "navharness.plugins.memory.goal",
    ("verifier", "llm"): "navharness.plugins.verifiers.llm",
    ("verifier", "self"): "navharness.plugins.verifiers.self",
    ("verifier", "none"): "navharness.plugins.verifiers.none",
    ("verifier", "vote"): "navharness.plugins.verifiers.vote",
    ("env", "embedded"): "navharness.plugins.envs.embedded",
    ("env", "habitat_vlnce"): "navharness.plugins.envs.habitat_vlnce",
    ("harness", "navharness"): "navharness.plugins.harnesses.navharness",
    ("harness", "single_agent"): "navharness.plugins.harnesses.single_agent",
    ("harness", "oracle"): "navharness.plugins.harnesses.baselines",
    ("harness", "random"): "navharness.plugins.harnesses.baselines",
    ("harness", "forward"): "navharness.plugins.harnesses.baselines",
    ("logger", "none"): "navharness.plugins.loggers.none",
    ("logger", "wandb"): "navharness.plugins.loggers.wandb",
}


class ConfigError(ValueError):
    """Bad user input, reported as one line before any model call."""


@dataclass
class PluginSpec:
    kind: str
    name: str
    factory: Callable[..., Any]
    config: type | None  # dataclass describing the plugin's config node


_REGISTRY: dict[tuple[str, str], PluginSpec] = {}


def register(kind: str, name: str, config: type | None = None) -> Callable[[Callable], Callable]:
    """Class/function decorator: ``@register("memory", "goal", config=GoalMemoryConfig)``."""
    if kind not in KINDS:
        raise ValueError(f"unknown plugin kind {kind!r}; kinds are {', '.join(KINDS)}")
    if config is not None and not is_dataclass(config):
        raise TypeError(f"config of {kind}.{name} must be a dataclass")

    def decorate(factory: Callable) -> Callable:
        _REGISTRY[(kind, name)] = PluginSpec(kind, name, factory, config)
        return factory

    return decorate


def _entry_points() -> dict[tuple[str, str], Any]:
    found = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        kind, _, name = ep.name.partition(".")
        if kind in KINDS and name:
            found[(kind, name)] = ep
    return found


def choices(kind: str) -> list[str]:
    names = {n for k, n in BUILTINS if k == kind}
    names |= {n for k, n in _REGISTRY if k == kind}
    names |= {n for k, n in _entry_points() if k == kind}
    return sorted(names)


def get(kind: str, name: str) -> PluginSpec:
    key = (kind, name)
    if key not in _REGISTRY:
        if key in BUILTINS:
            importlib.import_module(BUILTINS[key])
        elif (ep := _entry_points().get(key)) is not None:
            ep.load()
    if key not in _REGISTRY:
        raise ConfigError(f"unknown {kind} {name!r}; valid choices: {', '.join(choices(kind))}")
    return _REGISTRY[key]


def validate(kind: str, node: DictConfig | dict) -> Any:
    """Check a plugin's config node against its dataclass; returns the typed config object.

    The node names its plugin with ``name``; unknown keys and wrongly typed values fail
    here, with a one-line message, before any episode starts.
    """
    node = node if isinstance(node, DictConfig) else OmegaConf.create(node)
    name = node.get("name")
    if not name:
        raise ConfigError(f"the {kind} config has no 'name'")
    spec = get(kind, str(name))
    if spec.config is None:
        return node
    try:
        merged = OmegaConf.merge(OmegaConf.structured(spec.config), node)
        return OmegaConf.to_object(merged)
    except OmegaConfBaseException as err:
        raise ConfigError(f"{kind}={name}: {_one_line(err)}") from None


def build(kind: str, node: DictConfig | dict, **kwargs: Any) -> Any:
    """Validate the node and call the plugin's factory with the typed config."""
    cfg = validate(kind, node)
    return get(kind, str(node["name"])).factory(cfg, **kwargs)


def _one_line(err: Exception) -> str:
    lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
    keep = [ln for ln in lines if not ln.startswith(("full_key", "object_type", "reference_type"))]
    key = next((ln.split(":", 1)[1].strip() for ln in lines if ln.startswith("full_key:")), "")
    text = keep[0] if keep else type(err).__name__
    return f"{key}: {text}" if key and key not in text else text
