"""Checks shared by the report tests (imported via conftest's sys.path)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

#: MLflow metric key of each report table column.
METRIC_KEYS = {
    "n_classes": "partition/n_classes", "sr_top5": "test/sr_top5", "nsr_top1": "test/nsr_top1",
    "loss": "test/loss", "sr_top1": "test/sr_top1", "loc_median_m": "test/loc_median_m",
    "loc_within_18m": "test/loc_within_18m",
}


def assert_rows_match_runs(table, client) -> None:
    """Every row of a per-run table holds exactly its run's params and metrics."""
    for row in table.itertuples(index=False):
        run = client.get_run(row.run_id)
        assert row.strategy == run.data.params["strategy.name"]
        assert row.K == float(run.data.params["strategy.K"])
        assert row.seed == float(run.data.params["seed"])
        for column, key in METRIC_KEYS.items():
            assert getattr(row, column) == run.data.metrics[key], (column, row.run_id)


def assert_real_png(path: Path, min_side: int = 200) -> None:
    """``path`` is a PNG of a sensible size that is not one flat colour."""
    assert path.stat().st_size > 0
    with Image.open(path) as image:
        assert image.format == "PNG"
        assert min(image.size) >= min_side, image.size
        pixels = np.asarray(image.convert("RGB"))
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 10
