"""Turning a resolved config into MLflow params and a readable run name."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from vpcframe.tracking import names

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


#: Keys always in the run name (never repeated as a varying key).
_NAMED_ALWAYS = ("strategy", *(names.IDENTITY_COLUMNS[k] for k in ("strategy", "K", "seed")))


def _lookup(config: Mapping[str, Any], dotted: str) -> Any:
    node: Any = config
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    if isinstance(node, Mapping):  # a group choice: extractor=resnet18
        return node.get("name")
    return node


def _short(key: str) -> str:
    """``strategy.n_headings`` → ``n_headings``; any other key is kept whole."""
    return key[len("strategy."):] if key.startswith("strategy.") else key


def run_name(config: Mapping[str, Any], varying: Sequence[str] = ()) -> str:
    """:func:`default_run_name` plus ``key=value`` for each key in ``varying`` (dotted config
    keys; a group such as ``extractor`` shows its plugin name; ``strategy.`` is dropped from
    strategy params): ``"course_sectors K=10 n_headings=2 seed=0"``."""
    base = default_run_name(config)
    extra = [f"{_short(key)}={_lookup(config, key)}" for key in dict.fromkeys(varying)
             if key not in _NAMED_ALWAYS]
    if not extra:
        return base
    head, seed = base.rsplit(" ", 1)
    return " ".join([head, *extra, seed])


def name_keys(task_overrides: Sequence[str], sweep_overrides: Sequence[str] | None) -> list[str]:
    """The config keys a job's run name should show, besides strategy, K and seed.

    In a sweep (``sweep_overrides``: the sweep's command-line overrides, with their ``a,b``
    lists), every swept key, so that the jobs of one sweep get different names. For a single
    run (``sweep_overrides`` ``None``), every strategy parameter set on the command line.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    keys: list[str] = []
    if sweep_overrides is not None:
        for override in parser.parse_overrides(list(sweep_overrides)):
            if override.is_sweep_override() and not override.is_hydra_override():
                keys.append(override.key_or_group)
        return keys
    for override in parser.parse_overrides(list(task_overrides)):
        key = override.key_or_group
        if key.startswith("strategy.") and not override.is_delete():
            keys.append(key)
    return keys


def sweep_task_overrides(sweep_dir: str | Path) -> list[str] | None:
    """The task overrides of the sweep whose folder is ``sweep_dir`` (from the
    ``multirun.yaml`` Hydra's basic sweeper writes there), or ``None`` if there is none."""
    path = Path(sweep_dir) / "multirun.yaml"
    if not path.is_file():
        return None
    from omegaconf import OmegaConf

    master = OmegaConf.load(path)
    return [str(o) for o in OmegaConf.select(master, "hydra.overrides.task", default=[]) or []]


def job_run_name(config: Mapping[str, Any], hydra_cfg: Any) -> str:
    """The default run name of the Hydra job whose ``HydraConfig`` is ``hydra_cfg``:
    :func:`run_name` with the keys of :func:`name_keys` (the swept keys in a multirun)."""
    from hydra.types import RunMode

    sweep = None
    if hydra_cfg.mode == RunMode.MULTIRUN:
        sweep = sweep_task_overrides(hydra_cfg.sweep.dir)
    return run_name(config, name_keys([str(o) for o in hydra_cfg.overrides.task], sweep))
