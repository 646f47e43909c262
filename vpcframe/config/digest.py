"""The identity of a job's configuration: what it computes, not where it writes.

One rule, used wherever "the same config" matters: ``tracking.skip_completed`` finds a FINISHED
run of the same config (:mod:`vpcframe.tracking.completed`), and ``resume=true`` finds the
checkpoint of an interrupted run of the same config (:mod:`vpcframe.training.checkpoints`).
"""

from __future__ import annotations

import hashlib
import json
from typing import Any, Mapping

from vpcframe.config.schema import result_neutral_keys

#: Dotted keys left out of :func:`config_hash`: those the schema declares result-neutral
#: (:func:`vpcframe.config.schema.neutral`: where outputs, caches and the tracking store live,
#: whether to resume, checkpoint and progress settings, threads, workers, batch sizes of
#: inference, plots). The report averages over the same keys.
EXCLUDED_KEYS = result_neutral_keys()


def _without(config: Mapping[str, Any], dotted: str) -> dict[str, Any]:
    head, _, rest = dotted.partition(".")
    out = dict(config)
    if head not in out:
        return out
    if not rest:
        del out[head]
    elif isinstance(out[head], Mapping):
        out[head] = _without(out[head], rest)
    return out


def config_hash(resolved: Mapping[str, Any]) -> str:
    """24 hex digits: the SHA-256 of ``resolved`` (a plain, resolved config) as canonical JSON,
    without :data:`EXCLUDED_KEYS`. Equal configs give equal hashes whatever their key order."""
    trimmed: dict[str, Any] = dict(resolved)
    for dotted in EXCLUDED_KEYS:
        trimmed = _without(trimmed, dotted)
    text = json.dumps(trimmed, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]
