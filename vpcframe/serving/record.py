"""What a finished run records for prediction (called by vpcframe/tracking/experiment.py):
``predictions.csv`` + ``test_logits.npy``, ``plots/failure_gallery.png`` (with plots), and with
``tracking.log_model`` the pyfunc model in ``<job dir>/model`` and the run's ``model/``,
registered as ``tracking.register_model`` when set (docs/PREDICT.md)."""

from __future__ import annotations

import logging
import shutil
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vpcframe.serving.classes import class_table
from vpcframe.serving.predictions import write_predictions

if TYPE_CHECKING:
    from vpcframe.stages.results import ExperimentResult
    from vpcframe.tracking.mlflow_run import JobRun

log = logging.getLogger(__name__)

#: Run tag: seconds spent saving, logging and registering the model (bench/bench_model_logging.py).
MODEL_SECONDS_TAG = "vpcframe.model_logging_s"


def record_predictions(result: ExperimentResult, run: JobRun | None, tracking: Any,
                       plots_enabled: bool) -> list[tuple[Path, str | None]]:
    """Write the files into ``result.job_dir``, log the model to ``run`` (``tracking``: the
    ``tracking`` section, ``None``: no model); return the ``(file, artifact folder)`` pairs
    left for the recorder to log."""
    job_dir, final = Path(result.job_dir), result.final
    classes = class_table(result.train.poses, final.partition.labels, final.ctx.logits.shape[1])
    out = [(path, None) for path in write_predictions(job_dir, final.ctx, result.test, classes)]
    if plots_enabled:
        from vpcframe.plots.failures import plot_failure_gallery

        out.append((plot_failure_gallery(job_dir / "plots" / "failure_gallery.png", final.ctx,
                                         result.train, result.test), "plots"))
    if tracking is not None and tracking.log_model:
        started = time.perf_counter()
        try:
            model_dir = save_run_model(result, classes, None if run is None else run.run_id)
        except Exception as exc:  # e.g. a plugin backbone TorchScript cannot trace
            raise RuntimeError(f"saving the run's model failed: {type(exc).__name__}: {exc} "
                               f"(tracking.log_model=false skips it)") from exc
        if run is not None:
            run.client.log_artifacts(run.run_id, str(model_dir), "model")
            if getattr(tracking, "register_model", None):
                register_run_model(run, str(tracking.register_model))
            run.set_tags({MODEL_SECONDS_TAG: f"{time.perf_counter() - started:.3f}"})
    return out


def save_run_model(result: ExperimentResult, classes, run_id: str | None) -> Path:
    """Save the final round's classifier as ``<job dir>/model`` (replacing one) and return it."""
    from vpcframe.serving.pyfunc import MODEL_ARTIFACT, save_place_model, trace_network

    model_dir = Path(result.job_dir) / MODEL_ARTIFACT
    shutil.rmtree(model_dir, ignore_errors=True)
    example = result.test.images[:1]
    extractor = getattr(result.parts, "extractor", None)
    meta = {"image_size": int(example.shape[1]), "run_id": run_id,
            "mean": list(getattr(extractor, "mean", ())), "std": list(getattr(extractor, "std", ())),
            "resize": "Pillow bilinear to image_size x image_size, no rotation",
            "input": "(B, H, W, 3) uint8 RGB", "versions": plugin_versions(result.parts)}
    network = trace_network(result.final.fit.model, example)
    return save_place_model(model_dir, network, classes, meta, example)


def register_run_model(run: JobRun, name: str) -> str:
    """Register the run's ``model/`` as a new version of ``name`` (created if missing)."""
    from mlflow.exceptions import MlflowException

    try:
        run.client.create_registered_model(name)
    except MlflowException as exc:
        if "RESOURCE_ALREADY_EXISTS" not in str(exc.error_code):
            raise
    source = f"{run.client.get_run(run.run_id).info.artifact_uri}/model"
    version = run.client.create_model_version(name, source, run_id=run.run_id).version
    log.info("registered the model as %s version %s", name, version)
    return str(version)


def plugin_versions(parts: Any) -> dict[str, str]:
    """``{"vpcframe": version, "<kind>.<name>" or "metric.<key>": "dist==version"}`` of the
    run's plugins (from their entry points)."""
    from vpcframe import __version__
    from vpcframe.plugins.registry import get_registry

    versions = {"vpcframe": __version__}
    if parts is None:
        return versions
    plugins = {f"{kind}.{getattr(parts, kind).config.name}": (kind, getattr(parts, kind))
               for kind in ("dataset", "strategy", "extractor")}
    plugins.update({f"metric.{key}": ("metric", m) for key, m in parts.metrics.items()})
    for label, (kind, plugin) in plugins.items():
        try:
            versions[label] = get_registry().distribution(kind, plugin.config.name)
        except Exception:  # built by hand, not from an entry point
            versions[label] = "unknown distribution"
    return versions
