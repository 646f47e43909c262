"""What tells the runs of a sweep apart in the MLflow UI: the parent's short title, the tags
that the runs table's "Group by" uses, and the params a reader of a job's run needs.

See docs/TRACKING.md ("What a run records", "Compare in the UI") for the names.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping

from vpcframe.tracking import names
from vpcframe.tracking.params import flatten_config

#: Longest parent run title: what the runs table shows without cutting it.
MAX_TITLE_LENGTH = 40
TAG_PREFIX = "vpcframe."

#: Config keys (or prefixes ending in ``.``) that change no result: where things go, how fast
#: they run, how often they are logged or saved, where they resume from. Not logged as params
#: (the whole config is the run's ``config.yaml``); reports average over them.
RESULT_NEUTRAL = ("paths.", "tracking.", "plots.", "hydra.", "resume", "trainer.enable_progress_bar",
                  "trainer.num_threads", "trainer.ckpt_path", "trainer.checkpoint_every_n_steps",
                  "trainer.log_every_n_steps", "data.num_workers", "data.feature_batch_size",
                  "data.eval_batch_size", "extractor.weights_path")
#: Session ``info`` keys whose value depends on the cache state (decodes done by this run).
CACHE_DEPENDENT = ("n_decoded", "image_cache")


def is_result_neutral(key: str) -> bool:
    """Whether the dotted config ``key`` is one of :data:`RESULT_NEUTRAL`."""
    return any(key.startswith(p) if p.endswith(".") else key == p for p in RESULT_NEUTRAL)


def job_params(resolved: Mapping[str, Any]) -> dict[str, str]:
    """The MLflow params of a job: the flattened resolved config without the
    :data:`RESULT_NEUTRAL` keys. A strategy's params are its own config's keys only."""
    return {k: v for k, v in flatten_config(resolved).items() if not is_result_neutral(k)}


def _short(key: str) -> str:
    """``strategy.K`` → ``K``, ``trainer.max_epochs`` → ``max_epochs``, ``strategy`` kept."""
    return key.rsplit(".", 1)[-1]


def _parse(overrides: Iterable[str]) -> list[Any]:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create().parse_overrides(list(overrides))


def _n_values(override: Any) -> int | None:
    if not override.is_sweep_override():
        return 1
    from hydra.core.override_parser.types import ValueType

    if override.is_discrete_sweep() and override.value_type != ValueType.GLOB_CHOICE_SWEEP:
        return len(list(override.sweep_string_iterator()))
    return None  # an interval (Optuna) or a glob: known to the sweeper only


def sweep_overrides(task: Iterable[str], sweeper_params: Mapping[str, Any] | None) -> list[str]:
    """The overrides that define a sweep's jobs: ``hydra.sweeper.params`` (``key: values``)
    first, then the command line's ``task`` overrides (which win for the same key, as in
    Hydra's basic sweeper)."""
    task = [str(o) for o in task]
    given = {o.split("=", 1)[0].lstrip("+~") for o in task}
    own = [f"{k}={v}" for k, v in (sweeper_params or {}).items() if k not in given]
    return own + task


def swept_keys(overrides: Iterable[str]) -> list[str]:
    """The config keys (or groups) that ``overrides`` sweep, in order."""
    return [o.key_or_group for o in _parse(overrides)
            if o.is_sweep_override() and not o.is_hydra_override()]


def sweep_title(task: Iterable[str], sweeper_params: Mapping[str, Any] | None = None) -> str:
    """The parent run's name: what the sweep is, in at most :data:`MAX_TITLE_LENGTH` characters.

    ``experiment=paper_table1`` → ``paper_table1 · 12 jobs``; ``strategy=time,location
    seed=0,1,2,3`` → ``sweep strategy×seed · 8 jobs``; the job count is left out when the sweeper
    alone knows it (an interval or glob). The head is cut (ending ``…``), never the count.
    """
    task = [str(o) for o in task]
    parsed = _parse(sweep_overrides(task, sweeper_params))
    experiment = next((o.value() for o in parsed if o.key_or_group == "experiment"
                       and not o.is_sweep_override()), None)
    counts = [_n_values(o) for o in parsed if not o.is_hydra_override()]
    on_command_line = [_short(k) for k in swept_keys(task)]
    if not experiment:  # then every swept key is named
        on_command_line = [_short(k) for k in swept_keys(sweep_overrides(task, sweeper_params))]
    head = " ".join([str(experiment or "sweep"), "×".join(on_command_line)]).strip()
    n = None if None in counts else math.prod(counts)
    tail = "" if n is None else f" · {n} job{'s' if n != 1 else ''}"
    room = MAX_TITLE_LENGTH - len(tail)
    if len(head) > room:
        head = head[: room - 1].rstrip() + "…"
    return head + tail


def _lookup(config: Mapping[str, Any], dotted: str) -> Any:
    node: Any = config
    for part in dotted.split("."):
        node = node.get(part) if isinstance(node, Mapping) else None
    return node.get("name") if isinstance(node, Mapping) else node  # a group: its plugin name


def job_tags(resolved: Mapping[str, Any], parent_tags: Mapping[str, str] | None) -> dict[str, str]:
    """The grouping tags of a job's run: ``vpcframe.strategy``, ``vpcframe.seed`` and, in a sweep
    (``parent_tags``: the parent run's tags), ``vpcframe.sweep`` and ``vpcframe.<key>`` for each
    other swept key (``vpcframe.strategy.K``)."""
    tags = {names.STRATEGY_TAG: str(_lookup(resolved, "strategy")),
            names.SEED_TAG: str(resolved.get("seed"))}
    if parent_tags:
        if names.SWEEP_TAG in parent_tags:
            tags[names.SWEEP_TAG] = parent_tags[names.SWEEP_TAG]
        for key in filter(None, parent_tags.get(names.SWEPT_KEYS_TAG, "").split(",")):
            if key not in ("strategy", "seed"):
                tags[TAG_PREFIX + key] = str(_lookup(resolved, key))
    return tags


def _text(value: float) -> str:
    return str(int(value)) if float(value).is_integer() else repr(float(value))


def session_tags(info: Mapping[str, float]) -> dict[str, str]:
    """The ``data/*`` values of the sessions (``data/train_images``, ``data/test_camera``: the
    same for every run on the same data) as tags under the same names; the cache-dependent ones
    (:data:`CACHE_DEPENDENT`: ``data/train_n_decoded``) as ``system/train_n_decoded``."""
    tags = {}
    for key, value in info.items():
        if any(key.endswith("_" + c) for c in CACHE_DEPENDENT):
            key = names.SYSTEM_PREFIX + key.split("/", 1)[-1]
        tags[key] = _text(value)
    return tags


def parent_tags(run: Any) -> dict[str, str] | None:
    """The tags of the sweep parent of the job's ``run`` (a ``JobRun``), or ``None`` outside a
    sweep (or when the parent cannot be read: the job's tags then lack the sweep's)."""
    from vpcframe.tracking.mlflow_run import parent_run_id_from_env

    parent = parent_run_id_from_env()
    if not parent:
        return None
    try:
        return dict(run.client.get_run(parent).data.tags)
    except Exception:  # noqa: BLE001 - a label, not a result
        return None
