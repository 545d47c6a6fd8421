"""Plugin registry: lazy built-ins, entry-point discovery, structured-config validation."""

from __future__ import annotations

import subprocess
import sys
from importlib.metadata import EntryPoint

import pytest

from navharness import registry
from navharness.registry import ConfigError


def test_every_builtin_choice_is_listed_without_importing_it():
    assert {"goal", "none", "truncate"} <= set(registry.choices("memory"))
    assert {"llm", "self", "none", "vote"} <= set(registry.choices("verifier"))
    # in a fresh process: listing choices and building a memory plugin import no provider SDK or simulator
    code = ("import sys; from navharness import registry; registry.choices('backbone'); registry.choices('env');"
            "registry.build('memory', {'name': 'goal'});"
            "print([m for m in ('litellm', 'habitat', 'miniworld', 'navharness.plugins.backbones.litellm') if m in sys.modules])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_unknown_name_lists_the_valid_choices():
    with pytest.raises(ConfigError, match=r"unknown memory 'gaol'; valid choices: goal, none, truncate"):
        registry.get("memory", "gaol")


def test_wrong_type_and_unknown_key_fail_with_one_line():
    with pytest.raises(ConfigError) as err:
        registry.validate("memory", {"name": "truncate", "keep_last": "ten"})
    assert "keep_last" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="keep_lats"):
        registry.validate("memory", {"name": "truncate", "keep_lats": 3})


def test_validate_returns_the_typed_config():
    cfg = registry.validate("verifier", {"name": "vote", "samples": "5"})
    assert cfg.samples == 5 and type(cfg).__name__ == "VoteVerifierConfig"


def test_third_party_plugin_through_entry_point(monkeypatch):
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))  # forget the plugin afterwards
    ep = EntryPoint(name="memory.keep_nothing", value="thirdparty_plugin", group=registry.ENTRY_POINT_GROUP)
    monkeypatch.setattr(registry, "entry_points", lambda group: [ep] if group == registry.ENTRY_POINT_GROUP else [])
    monkeypatch.delitem(sys.modules, "thirdparty_plugin", raising=False)
    assert "keep_nothing" in registry.choices("memory")
    assert "thirdparty_plugin" not in sys.modules  # listed lazily, not imported
    plugin = registry.build("memory", {"name": "keep_nothing", "factor": 3})
    assert plugin.cfg.factor == 3


def test_register_rejects_unknown_kind():
    with pytest.raises(ValueError, match="kinds are"):
        registry.register("planner", "x")
