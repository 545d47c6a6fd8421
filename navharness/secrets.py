"""Keeping API keys out of everything navharness writes.

Keys are only ever read from environment variables at call time. As a second line of
defence, configs passed to loggers go through `redact`: values under secret-looking keys,
and any occurrence of a secret environment variable's value, are replaced.
"""

from __future__ import annotations

import os
import re
from typing import Any

SECRET_KEY = re.compile(r"(api_?key|secret|token|password|authorization)$", re.IGNORECASE)
SECRET_ENV = re.compile(r"(API_KEY|_TOKEN|_SECRET|PASSWORD)$")
MASK = "***"


def secret_values() -> list[str]:
    """Values of environment variables that look like credentials (long enough to matter)."""
    return [v for k, v in os.environ.items() if SECRET_ENV.search(k) and len(v) >= 8]


def redact(value: Any, _secrets: list[str] | None = None) -> Any:
    secrets = secret_values() if _secrets is None else _secrets
    if isinstance(value, dict):
        return {k: MASK if isinstance(k, str) and SECRET_KEY.search(k) and isinstance(v, str) and v
                else redact(v, secrets) for k, v in value.items()}
    if isinstance(value, list):
        return [redact(v, secrets) for v in value]
    if isinstance(value, str):
        for s in secrets:
            value = value.replace(s, MASK)
    return value
