"""Turning a resolved config into MLflow params and a readable run name."""

from __future__ import annotations

from typing import Any, Mapping

#: MLflow's limit on a param value's length.
MAX_PARAM_LENGTH = 6000


def flatten_config(config: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Flatten nested mappings to dotted keys (``{"strategy": {"K": 5}}`` → ``{"strategy.K": "5"}``).

    Lists are kept as one value (``"[1, 5]"``); ``None`` becomes ``"None"``. Values longer than
    MLflow accepts are truncated with a trailing ``...``.
    """
    flat: dict[str, str] = {}
    for key, value in config.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_config(value, prefix=dotted + "."))
        else:
            text = str(value)
            if len(text) > MAX_PARAM_LENGTH:
                text = text[: MAX_PARAM_LENGTH - 3] + "..."
            flat[dotted] = text
    return flat


def default_run_name(config: Mapping[str, Any]) -> str:
    """``"<strategy> K=<K> seed=<seed>"`` (K left out for strategies without one)."""
    strategy = config.get("strategy") or {}
    parts = [str(strategy.get("name", "run"))]
    if "K" in strategy:
        parts.append(f"K={strategy['K']}")
    parts.append(f"seed={config.get('seed', 0)}")
    return " ".join(parts)
