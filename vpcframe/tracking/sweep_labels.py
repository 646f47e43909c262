"""What tells runs apart in the MLflow UI: a sweep's short title, the tags the runs table's
"Group by" uses, the params a reader needs (docs/TRACKING.md, "What a run records"), and the
earlier runs a resumed sweep reused (so that its report has every job)."""

from __future__ import annotations

import logging
import math
import os
from typing import Any, Iterable, Mapping

from vpcframe.config.schema import result_neutral_keys
from vpcframe.tracking import names
from vpcframe.tracking.params import _lookup, flatten_config

log = logging.getLogger(__name__)

#: Longest parent run title: what the runs table shows without cutting it.
MAX_TITLE_LENGTH = 40
#: Config keys (or prefixes ending in ``.``) that change no result: where things go, how fast
#: they run, how often they are logged or saved, where they resume from. Not logged as params
#: (the whole config is the run's ``config.yaml``); reports average over them.
RESULT_NEUTRAL = ("hydra.", "extractor.weights_path",  # #20: the core's keys are the schema's
                  *(f"{key}." for key in result_neutral_keys()), *result_neutral_keys())
#: Config groups whose choice is also a param under the group's name (``strategy: location``):
#: it sorts before the group's own settings, so MLflow's compare view (which plots the first
#: three differing params, alphabetically) shows the strategy, not its private settings.
CHOICE_PARAMS = ("dataset", "extractor", "strategy")


def is_result_neutral(key: str) -> bool:
    """Whether the dotted config ``key`` is one of :data:`RESULT_NEUTRAL`."""
    return any(key.startswith(p) if p.endswith(".") else key == p for p in RESULT_NEUTRAL)


def job_params(resolved: Mapping[str, Any]) -> dict[str, str]:
    """A job's MLflow params: the :data:`CHOICE_PARAMS` and the flattened resolved config without
    the :data:`RESULT_NEUTRAL` keys (a strategy's params are its own config's keys only;
    ``class_target.*`` only when ``class_target.n_classes`` is set)."""
    params = {g: str(_lookup(resolved, g)) for g in CHOICE_PARAMS if isinstance(resolved.get(g), Mapping)}
    params.update((k, v) for k, v in flatten_config(resolved).items() if not is_result_neutral(k))
    if (resolved.get("class_target") or {}).get("n_classes") is None:  # #26's search is off
        params = {k: v for k, v in params.items() if not k.startswith("class_target.")}
    return params


def _parse(overrides: Iterable[str]) -> list[Any]:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(list(overrides))


def _n_values(override: Any) -> int | None:
    """How many values ``override`` gives its key; ``None`` for an interval (Optuna) or a glob."""
    from hydra.core.override_parser.types import ValueType

    if not override.is_sweep_override():
        return 1
    if override.is_discrete_sweep() and override.value_type != ValueType.GLOB_CHOICE_SWEEP:
        return len(list(override.sweep_string_iterator()))
    return None


def sweep_overrides(task: Iterable[str], sweeper_params: Mapping[str, Any] | None) -> list[str]:
    """The overrides that define a sweep's jobs: ``hydra.sweeper.params`` (``key: values``) that
    the command line's ``task`` overrides do not set (they win, as in Hydra's basic sweeper),
    then ``task``."""
    task = [str(o) for o in task]
    given = {o.split("=", 1)[0].lstrip("+~") for o in task}
    return [f"{k}={v}" for k, v in (sweeper_params or {}).items() if k not in given] + task


def swept_keys(overrides: Iterable[str]) -> list[str]:
    """The config keys (or groups) that ``overrides`` sweep, in order."""
    return [o.key_or_group for o in _parse(overrides)
            if o.is_sweep_override() and not o.is_hydra_override()]


def sweep_title(task: Iterable[str], sweeper_params: Mapping[str, Any] | None = None,
                n_trials: int | None = None) -> str:
    """The parent run's name, at most :data:`MAX_TITLE_LENGTH` characters: ``paper_table1 · 12
    jobs`` (an experiment preset, plus the keys the command line sweeps), ``sweep strategy×seed
    · 8 jobs`` otherwise; an interval or glob sweep gives ``· <n_trials> trials`` (Optuna's) or
    no count. The head is cut (``…``)."""
    task = [str(o) for o in task]
    parsed = _parse(sweep_overrides(task, sweeper_params))
    experiment = next((o.value() for o in parsed if o.key_or_group == "experiment"
                       and not o.is_sweep_override()), None)
    keys = swept_keys(task if experiment else sweep_overrides(task, sweeper_params))
    head = f"{experiment or 'sweep'} {'×'.join(k.rsplit('.', 1)[-1] for k in keys)}".strip()
    counts = [_n_values(o) for o in parsed if not o.is_hydra_override()]
    n = None if None in counts else math.prod(counts)
    tail = "" if n is None else f" · {n} job{'s' if n != 1 else ''}"
    tail = f" · {n_trials} trials" if n is None and n_trials else tail
    room = MAX_TITLE_LENGTH - len(tail)
    return (head if len(head) <= room else head[: room - 1].rstrip() + "…") + tail


def job_tags(resolved: Mapping[str, Any], parent_tags: Mapping[str, str] | None) -> dict[str, str]:
    """A job's grouping tags: ``vpcframe.strategy``, ``vpcframe.seed`` and, in a sweep
    (``parent_tags``: its parent run's tags), ``vpcframe.sweep`` and ``vpcframe.<key>`` for
    each other swept key (``vpcframe.strategy.K``)."""
    tags = {names.STRATEGY_TAG: str(_lookup(resolved, "strategy")),
            names.SEED_TAG: str(resolved.get("seed"))}
    parent_tags = parent_tags or {}
    if names.SWEEP_TAG in parent_tags:
        tags[names.SWEEP_TAG] = parent_tags[names.SWEEP_TAG]
    for key in parent_tags.get(names.SWEPT_KEYS_TAG, "").split(","):
        if key not in ("", "strategy", "seed"):
            tags[f"vpcframe.{key}"] = str(_lookup(resolved, key))
    return tags


def session_tags(info: Mapping[str, float]) -> dict[str, str]:
    """The sessions' ``data/*`` numbers (constants of the data: ``data/train_images``) as tags
    of the same names; those that depend on the image cache's state (``data/train_n_decoded``)
    as ``system/train_n_decoded``."""
    def text(value: float) -> str:
        return str(int(value)) if float(value).is_integer() else repr(float(value))

    return {(names.SYSTEM_PREFIX + key[5:] if key.endswith("_n_decoded") else key): text(value)
            for key, value in info.items()}


def parent_tags(run: Any) -> dict[str, str] | None:
    """The tags of the sweep parent of the job's ``run`` (a ``JobRun``); ``None`` outside a sweep
    or when it cannot be read (the job's run then lacks the sweep's tags)."""
    try:
        parent = os.environ.get(names.SWEEP_PARENT_ENV) or None  # #20: no import up to mlflow_run
        return dict(run.client.get_run(parent).data.tags) if parent else None
    except Exception:  # noqa: BLE001 - a label, not a result
        return None


def note_reused_run(client: Any, run: Any, parent_run_id: str | None) -> None:
    """Tag the sweep's parent run (``parent_run_id``; ``None``: no sweep) with the FINISHED
    ``run`` a skipped job reused: ``vpcframe.reused.<run id> = <run name>``. Only warns on
    failure (the job's result is known; the report then lacks one row)."""
    if parent_run_id and parent_run_id != run.info.run_id:
        try:
            client.set_tag(parent_run_id, names.REUSED_TAG_PREFIX + run.info.run_id,
                           run.info.run_name or "")
        except Exception as exc:  # noqa: BLE001
            log.warning("could not record the reused run %s on the parent run %s: %s",
                        run.info.run_id, parent_run_id, exc)


def reused_run_ids(parent_tags: Mapping[str, str]) -> list[str]:
    """The ids of the earlier runs a sweep reused, from its parent run's tags (sorted)."""
    prefix = names.REUSED_TAG_PREFIX
    return sorted(k[len(prefix):] for k in parent_tags if k.startswith(prefix))
