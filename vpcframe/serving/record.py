"""What a finished run records for prediction (called by the run's recorder,
vpcframe/tracking/experiment.py): ``predictions.csv`` + ``test_logits.npy`` (always),
``plots/failure_gallery.png`` (with plots), and the pyfunc model (``tracking.log_model``,
default on) in ``<job dir>/model`` and the run's ``model/`` artifact, registered as
``tracking.register_model`` when that is set.
"""

from __future__ import annotations

import logging
import shutil
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vpcframe.serving.classes import class_table
from vpcframe.serving.predictions import write_predictions

if TYPE_CHECKING:
    from vpcframe.pipeline import ExperimentResult
    from vpcframe.tracking.mlflow_run import JobRun

log = logging.getLogger(__name__)

#: Tag of the run: seconds spent saving and logging its model (bench/bench_model_logging.py).
MODEL_SECONDS_TAG = "vpcframe.model_logging_s"


def record_predictions(result: ExperimentResult, run: JobRun | None, tracking: Any,
                       plots_enabled: bool) -> list[tuple[Path, str | None]]:
    """Write the module's files into ``result.job_dir`` and log the model to ``run``; return
    the other ``(file, artifact folder)`` pairs for the recorder to log. ``tracking``: the
    run's ``tracking`` section (``log_model``, ``register_model``); ``None``: no model."""
    job_dir = Path(result.job_dir)
    final = result.final
    classes = class_table(result.train.poses, final.partition.labels, final.ctx.logits.shape[1])
    out = [(path, None) for path in write_predictions(job_dir, final.ctx, result.test, classes)]
    if plots_enabled:
        from vpcframe.plots.failures import FAILURE_GALLERY, plot_failure_gallery

        png = plot_failure_gallery(job_dir / "plots" / FAILURE_GALLERY, final.ctx, result.train,
                                   result.test)
        out.append((Path(png), "plots"))
    if tracking is not None and tracking.log_model:
        started = time.perf_counter()
        model_dir = save_run_model(result, classes, None if run is None else run.run_id)
        if run is not None:
            run.client.log_artifacts(run.run_id, str(model_dir), "model")
            name = getattr(tracking, "register_model", None)
            if name:
                register_run_model(run, str(name))
            run.set_tags({MODEL_SECONDS_TAG: f"{time.perf_counter() - started:.3f}"})
    return out


def save_run_model(result: ExperimentResult, classes, run_id: str | None) -> Path:
    """Save the final round's classifier as the pyfunc model folder ``<job dir>/model``
    (replacing an older one) and return it."""
    from vpcframe.serving.pyfunc import MODEL_ARTIFACT, save_place_model, trace_network

    model_dir = Path(result.job_dir) / MODEL_ARTIFACT
    if model_dir.exists():
        shutil.rmtree(model_dir)
    example = result.test.images[:1]
    extractor = getattr(result.parts, "extractor", None)
    meta = {"image_size": int(example.shape[1]), "run_id": run_id,
            "mean": list(getattr(extractor, "mean", ()) or ()),
            "std": list(getattr(extractor, "std", ()) or ()),
            "resize": "Pillow bilinear to image_size x image_size, no rotation",
            "input": "(B, H, W, 3) uint8 RGB", "versions": plugin_versions(result.parts)}
    network = trace_network(result.final.fit.model, example)
    return save_place_model(model_dir, network, classes, meta, example)


def register_run_model(run: JobRun, name: str) -> str:
    """Register the run's ``model/`` artifact as a new version of registered model ``name``
    (created when missing); return the version."""
    from mlflow.exceptions import MlflowException

    try:
        run.client.create_registered_model(name)
    except MlflowException as exc:
        if "RESOURCE_ALREADY_EXISTS" not in str(exc.error_code):
            raise
    source = f"{run.client.get_run(run.run_id).info.artifact_uri}/model"
    version = run.client.create_model_version(name, source, run_id=run.run_id)
    log.info("registered the model as %s version %s", name, version.version)
    return str(version.version)


def plugin_versions(parts: Any) -> dict[str, str]:
    """``{"vpcframe": version, "<kind>.<name>": "dist==version", "metric.<key>": ...}`` of the
    run's plugins (from their entry points, nothing loaded)."""
    from vpcframe import __version__
    from vpcframe.plugins.registry import get_registry

    versions = {"vpcframe": __version__}
    if parts is None:
        return versions
    registry = get_registry()
    plugins = {f"{kind}.{plugin.config.name}": (kind, plugin) for kind, plugin in
               (("dataset", parts.dataset), ("strategy", parts.strategy),
                ("extractor", parts.extractor))}
    plugins.update({f"metric.{key}": ("metric", m) for key, m in parts.metrics.items()})
    for label, (kind, plugin) in plugins.items():
        try:
            versions[label] = registry.distribution(kind, plugin.config.name)
        except Exception:  # built by hand, not from an entry point
            versions[label] = "unknown distribution"
    return versions
