"""Source templates of a new plugin distribution, one module and one test per kind.

Placeholders (``str.format``): ``{name}`` entry-point name, ``{dist}`` distribution name,
``{package}`` import package, ``{cls}`` plugin class, ``{config}`` its config dataclass,
``{kind}``, ``{group}`` entry-point group, ``{section}`` config section (``strategy``,
``metrics.<name>``...), ``{api}`` the plugin API version. Literal braces are doubled. The
package-wide templates (pyproject, README, ``__init__``) get ``{kinds}`` (``strategy and
metric``), ``{entry_points}`` (one ``[project.entry-points."<group>"]`` table per kind) and
``{usage}`` / ``{layout}`` (one line per kind). Generated tests import only public API.
"""

from __future__ import annotations

PYPROJECT = '''[build-system]
requires = ["setuptools>=68"]
build-backend = "setuptools.build_meta"

[project]
name = "{dist}"
version = "0.1.0"
description = "vpcframe plugins: {name} ({kinds})."
requires-python = ">=3.10"
dependencies = ["vpcframe"]

[project.optional-dependencies]
test = ["pytest>=7.4"]

# One line per plugin plugs it in; after `pip install`: {usage}
{entry_points}
[tool.setuptools.packages.find]
where = ["src"]

[tool.pytest.ini_options]
testpaths = ["tests"]
'''

INIT = '''"""{dist}: vpcframe plugins named ``{name}`` ({kinds}; one module per kind).

Nothing is imported here, so that listing plugins stays cheap."""
'''

STRATEGY = '''"""``{name}``: a vpcframe partitioning strategy (contract: ``vpcframe.api.Strategy``).

Replace the body of :meth:`{cls}.partition` with your own idea; keep the contract: one integer
label per training image, contiguous from 0, the same for the same seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vpcframe.api import (
    Poses,
    Strategy,
    StrategyConfig,
    check_int,
    cue_values,
    equal_intervals,
    group_labels,
    require_at_most_images,
)


@dataclass
class {config}(StrategyConfig):
    """Parameters, set as ``strategy.<key>=...``. ``K``: number of travel intervals (>= 1)."""

    K: int = 10

    def __post_init__(self) -> None:
        check_int("strategy.K", self.K, 1)


class {cls}(Strategy):
    """K equal intervals of travelled distance (a starting point to edit)."""

    config_class = {config}
    needs_features = False  # True: partition() receives (N, D) float32 appearance features
    plugin_api_version = {api}

    def check_inputs(self, n_images: int) -> None:
        require_at_most_images("K", self.config.K, n_images)

    def partition(self, poses: Poses, features: np.ndarray | None, seed: int) -> np.ndarray:
        where = equal_intervals(cue_values(poses, "location"), self.config.K)
        return group_labels(where)
'''

STRATEGY_TEST = '''"""``{name}`` keeps the strategy contract, is selectable by name (vpcframe.testing)."""

from vpcframe.testing import check_entry_point, check_strategy
from {package}.strategy import {cls}


def test_keeps_the_strategy_contract():
    assert check_strategy({cls}, "{name}", K=4) > 0


def test_strategy_is_selectable_by_its_entry_point():
    assert check_entry_point("strategy", "{name}") is {cls}
'''

METRIC = '''"""``{name}``: a vpcframe metric (contract: ``vpcframe.api.Metric``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from vpcframe.api import EvalContext, Metric, MetricConfig, MetricDisplay, check_int


@dataclass
class {config}(MetricConfig):
    """Parameters, set as ``{section}.<key>=...``. ``top``: rank threshold (>= 1)."""

    top: int = 3

    def __post_init__(self) -> None:
        check_int("{section}.top", self.top, 1)


class {cls}(Metric):
    """``{name}``: share of valid test images whose true class is among the ``top`` scores."""

    config_class = {config}
    plugin_api_version = {api}

    @classmethod
    def display(cls, key: str) -> MetricDisplay | None:
        return MetricDisplay("{name}", "share", 1, better="higher") if key == "{name}" else None

    def compute(self, ctx: EvalContext) -> dict[str, float]:
        valid = ctx.valid
        if not valid.any():
            return {{"{name}": float("nan")}}
        logits, truth = ctx.logits[valid], ctx.gt_labels[valid]
        rank = (logits > logits[np.arange(len(truth)), truth][:, None]).sum(axis=1)
        return {{"{name}": float(np.mean(rank < self.config.top))}}
'''

METRIC_TEST = '''"""``{name}`` keeps the metric contract, is selectable by name (vpcframe.testing)."""

from vpcframe.testing import check_entry_point, check_metric
from {package}.metric import {cls}


def test_keeps_the_metric_contract():
    values = check_metric({cls}, "{name}", top=2)
    assert 0.0 <= values["{name}"] <= 1.0


def test_metric_is_selectable_by_its_entry_point():
    assert check_entry_point("metric", "{name}") is {cls}
'''

EXTRACTOR = '''"""``{name}``: a vpcframe feature extractor (contract: ``vpcframe.api.Extractor``).
torch is imported inside the methods, so listing plugins does not load it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from vpcframe.api import Extractor, ExtractorConfig, check_choice, check_int


@dataclass
class {config}(ExtractorConfig):
    """Parameters, set as ``extractor.<key>=...``. ``width``: channels of the CNN (>= 1)."""

    weights: str = "none"
    image_size: int = 32
    width: int = 16

    def __post_init__(self) -> None:
        check_choice("extractor.weights", self.weights, ("none",))
        check_int("extractor.image_size", self.image_size, 4, 1024)
        check_int("extractor.width", self.width, 1, 512)


class {cls}(Extractor):
    """Descriptor and backbone: one small randomly initialised CNN (edit to load your own)."""

    config_class = {config}
    plugin_api_version = {api}

    @property
    def descriptor_dim(self) -> int:
        return self.config.width

    def preprocess(self, images: Any) -> Any:
        return images.permute(0, 3, 1, 2).float().div(127.5).sub(1.0)

    def _net(self) -> Any:
        import torch
        from torch import nn

        state = torch.random.get_rng_state()
        torch.manual_seed(0)
        try:
            return nn.Sequential(nn.Conv2d(3, self.config.width, 3, padding=1), nn.ReLU(),
                                 nn.AdaptiveAvgPool2d(1), nn.Flatten())
        finally:
            torch.random.set_rng_state(state)

    def build_descriptor_model(self) -> Any:
        return self._net().eval()

    def build_backbone(self) -> tuple[Any, int]:
        return self._net(), self.config.width

    def fingerprint(self) -> dict[str, Any]:
        return {{"extractor": "{name}", "width": self.config.width, "image_size": self.config.image_size}}
'''

EXTRACTOR_TEST = '''"""``{name}`` keeps the extractor contract, is selectable by name (vpcframe.testing)."""

from vpcframe.testing import check_entry_point, check_extractor
from {package}.extractor import {cls}


def test_keeps_the_extractor_contract():
    assert check_extractor({cls}, "{name}", image_size=16, width=8) == 8


def test_extractor_is_selectable_by_its_entry_point():
    assert check_entry_point("extractor", "{name}") is {cls}
'''

DATASET = '''"""``{name}``: a vpcframe dataset (contract: ``vpcframe.api.Dataset``). This starting point
makes two sessions of random images on generated trajectories; load your own files instead."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from vpcframe.api import Dataset, DatasetConfig, SessionPair, check_int
from vpcframe.testing import make_session


@dataclass
class {config}(DatasetConfig):
    """Parameters, set as ``dataset.<key>=...``. ``n_images``: images per session (>= 2)."""

    n_images: int = 60

    def __post_init__(self) -> None:
        check_int("dataset.n_images", self.n_images, 2)


class {cls}(Dataset):
    """Two sessions, ``train`` and ``test``, of ``n_images`` images each."""

    config_class = {config}
    plugin_api_version = {api}

    def load(self, image_size: int, cache_dir: Path) -> SessionPair:
        n = self.config.n_images
        return SessionPair(train=make_session(n, image_size, "loop", seed=0, name="train"),
                           test=make_session(n, image_size, "loop", seed=1, name="test"))
'''

DATASET_TEST = '''"""``{name}`` keeps the dataset contract, is selectable by name (vpcframe.testing)."""

from vpcframe.testing import check_entry_point, check_dataset
from {package}.dataset import {cls}


def test_keeps_the_dataset_contract(tmp_path):
    check_dataset({cls}, tmp_path, "{name}", image_size=16, n_images=10)


def test_dataset_is_selectable_by_its_entry_point():
    assert check_entry_point("dataset", "{name}") is {cls}
'''

README = '''# {dist}

vpcframe plugins named `{name}` ({kinds}), registered through entry points (see
`pyproject.toml`). Written by `vpcframe new-plugin`; the walkthrough is vpcframe's
`docs/PLUGINS.md`.

```bash
# from the vpcframe checkout: its virtualenv's pip (or `source .venv/bin/activate` first)
.venv/bin/pip install -e {folder}
.venv/bin/vpcframe-plugins                    # lists {name} from {dist}==0.1.0
.venv/bin/python -m pytest {folder}/tests     # the contract tests (vpcframe.testing)
{usage_lines}
```

{layout}
- `tests/`: `vpcframe.testing` checks of each contract and of each entry point.
'''

#: kind → (module template, test template, example command-line usage).
KIND_TEMPLATES = {
    "strategy": (STRATEGY, STRATEGY_TEST, "strategy={name} strategy.K=20"),
    "metric": (METRIC, METRIC_TEST, "metrics=[sr,nsr,{name}] metrics.{name}.top=5"),
    "extractor": (EXTRACTOR, EXTRACTOR_TEST, "extractor={name} extractor.width=32"),
    "dataset": (DATASET, DATASET_TEST, "dataset={name} dataset.n_images=200"),
}
