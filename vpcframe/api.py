"""The public plugin API: what a plugin distribution may import from vpcframe.

Everything a plugin needs is re-exported here; importing from the modules named below is
equally supported (they are the same objects), anything else in vpcframe is internal and may
change without notice. See ``docs/PLUGINS.md``.

======================  ==========================================================================
Contracts               :class:`Strategy`, :class:`Extractor`, :class:`Metric`, :class:`Dataset`,
                        their configs, :class:`EvalContext`, :func:`check_labels`
                        (``vpcframe/plugins/contracts.py``)
Data types              :class:`Poses`, :class:`Session`, :class:`SessionPair` (``vpcframe/types.py``)
Parameter checks        ``check_int``, ``check_real``, ``check_choice``, ... (``vpcframe/validation.py``),
                        :func:`require_at_most_images` (``vpcframe/strategies/base.py``)
Labels                  :func:`group_labels`, :func:`relabel_first_appearance`
                        (``vpcframe/strategies/labels.py``)
Intervals, headings     :func:`cue_values`, :func:`equal_intervals` (``vpcframe/strategies/cues.py``),
                        :func:`heading_bins`, :func:`n_heading_bins` (``vpcframe/strategies/headings.py``),
                        :func:`heading_difference_deg`, :func:`wrap_angle` (``vpcframe/geometry.py``)
In-process plugins      :func:`register` (``vpcframe/plugins/in_process.py``)
Test kit                :mod:`vpcframe.testing` (``check_strategy``, ``check_entry_point``, ...)
Dataset building        :func:`cached_folder`, :func:`is_cached_folder`, :data:`CACHED_FOLDER_MANIFEST`
                        (``vpcframe/cached_folder.py``), :func:`content_key` (``vpcframe/storage.py``),
                        :func:`load_nclt_session` (``vpcframe/data/nclt.py``),
                        :func:`write_nclt_groundtruth`, :func:`write_nclt_image`
                        (``vpcframe/data/nclt_layout.py``), :func:`match_to_training`
                        (``vpcframe/groundtruth.py``: the ground-truth rule, docs/METHOD.md)
======================  ==========================================================================

Versioning: :data:`PLUGIN_API_VERSION` is an integer raised only when something above changes in
a way that breaks existing plugins (a removed name, a changed signature or contract); additions
keep it. A plugin class may declare ``plugin_api_version = N``; the registry refuses to load it
when ``N`` differs from this vpcframe's :data:`PLUGIN_API_VERSION`, with a message naming both.
A plugin that declares nothing is loaded (and gets no such protection).
"""

from __future__ import annotations

from vpcframe.geometry import heading_difference_deg, wrap_angle
from vpcframe.plugins.contracts import (
    Dataset,
    DatasetConfig,
    EvalContext,
    Extractor,
    ExtractorConfig,
    Metric,
    MetricConfig,
    MetricDisplay,
    PluginConfig,
    Strategy,
    StrategyConfig,
    check_labels,
)
from vpcframe.plugins.in_process import register
from vpcframe.plugins.version import PLUGIN_API_VERSION
from vpcframe.strategies.base import require_at_most_images
from vpcframe.strategies.cues import cue_values, equal_intervals
from vpcframe.strategies.headings import heading_bins, n_heading_bins
from vpcframe.strategies.labels import group_labels, relabel_first_appearance
from vpcframe.types import Poses, Session, SessionPair
from vpcframe.validation import (
    check_bool,
    check_choice,
    check_int,
    check_optional_int,
    check_real,
)

__all__ = [
    "PLUGIN_API_VERSION", "register",
    "Dataset", "DatasetConfig", "EvalContext", "Extractor", "ExtractorConfig", "Metric",
    "MetricConfig", "MetricDisplay", "PluginConfig", "Strategy", "StrategyConfig", "check_labels",
    "Poses", "Session", "SessionPair",
    "check_bool", "check_choice", "check_int", "check_optional_int", "check_real",
    "require_at_most_images",
    "group_labels", "relabel_first_appearance", "cue_values", "equal_intervals",
    "heading_bins", "n_heading_bins", "heading_difference_deg", "wrap_angle",
]

# --- Dataset building (issue #20: what the synthetic world, plugins/vpcframe-synthetic, needs) ---
# Imported on first use (PEP 562), so that importing vpcframe.api stays light (no scipy, no
# image cache): ``from vpcframe.api import cached_folder`` gives the object named here.
_DATASET_BUILDING = {
    "CACHED_FOLDER_MANIFEST": ("vpcframe.cached_folder", "MANIFEST_NAME"),
    "cached_folder": ("vpcframe.cached_folder", "cached_folder"),
    "is_cached_folder": ("vpcframe.cached_folder", "is_cached_folder"),
    "content_key": ("vpcframe.storage", "content_key"),
    "load_nclt_session": ("vpcframe.data.nclt", "load_nclt_session"),
    "write_nclt_groundtruth": ("vpcframe.data.nclt_layout", "write_groundtruth"),
    "write_nclt_image": ("vpcframe.data.nclt_layout", "write_camera_image"),
    "match_to_training": ("vpcframe.groundtruth", "match_to_training"),
}
__all__ += list(_DATASET_BUILDING)


def __getattr__(name: str) -> object:
    if name not in _DATASET_BUILDING:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    module, attribute = _DATASET_BUILDING[name]
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


# --- end of the dataset-building block ---
