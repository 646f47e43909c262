"""The run's classifier as an MLflow pyfunc model (``runs:/<id>/model`` and ``<job dir>/model``).

Artifacts: ``network.pt`` (TorchScript of the fine-tuned classifier in eval mode, the
extractor's preprocessing inside: ``(B, S, S, 3)`` uint8 RGB → ``(B, C)`` float32 logits),
``classes.csv`` (vpcframe/serving/classes.py) and ``model.json`` (``image_size`` S, mean/std,
resize rule, ``top_k``, run id, versions). Loading needs torch, pandas, Pillow, MLflow and this
module only: no Hydra, no config. ``predict`` takes a ``(B, H, W, 3)`` uint8 RGB array (other
sizes resized to S×S, Pillow bilinear as the loaders) and returns vpcframe/serving/topk.py's
table; param ``top_k``.
"""

from __future__ import annotations

import contextlib
import json
import os
import warnings
from importlib.metadata import version
from pathlib import Path
from typing import Any

import mlflow.pyfunc
import numpy as np
import pandas as pd

MODEL_ARTIFACT = "model"
NETWORK_FILE, CLASSES_FILE, META_FILE = "network.pt", "classes.csv", "model.json"
DEFAULT_TOP_K = 5
#: MLflow's switch for its artifact progress bars; off while the model folder is written (it
#: copies three local files and would print "Downloading artifacts" three times) unless set.
PROGRESS_BAR_ENV = "MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR"


def resize_batch(images: Any, size: int) -> np.ndarray:
    """``images`` (``(B, H, W, 3)`` or ``(H, W, 3)`` uint8, or a list of ``(H, W, 3)``) as a
    ``(B, size, size, 3)`` uint8 array; ``ValueError`` naming the image otherwise."""
    from PIL import Image

    items = [images] if isinstance(images, np.ndarray) and images.ndim == 3 else list(images)
    out = np.empty((len(items), size, size, 3), dtype=np.uint8)
    for i, a in enumerate(map(np.asarray, items)):
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3:
            raise ValueError(f"image {i}: expected an (H, W, 3) uint8 RGB array, got {a.shape} {a.dtype}")
        if a.shape[:2] != (size, size):
            a = np.asarray(Image.fromarray(a).resize((size, size), Image.Resampling.BILINEAR))
        out[i] = a
    return out


with warnings.catch_warnings():  # MLflow's hint to type predict's input: it takes an array
    warnings.simplefilter("ignore", UserWarning)

    class PlaceModel(mlflow.pyfunc.PythonModel):
        """The pyfunc model of the module docstring."""

        def load_context(self, context) -> None:
            import torch

            self.network = torch.jit.load(context.artifacts["network"], map_location="cpu").eval()
            self.classes = pd.read_csv(context.artifacts["classes"])
            self.meta = json.loads(Path(context.artifacts["meta"]).read_text())

        def logits(self, images: Any, batch_size: int = 64) -> np.ndarray:
            """``(B, C)`` float32 logits of ``images`` (as :func:`resize_batch` takes them)."""
            import torch

            batch = resize_batch(images, int(self.meta["image_size"]))
            out = [np.empty((0, len(self.classes)), np.float32)]
            with torch.inference_mode():
                for start in range(0, len(batch), batch_size):
                    out.append(self.network(torch.from_numpy(batch[start:start + batch_size])).numpy())
            return np.concatenate(out)

        def predict(self, context, model_input, params: dict[str, Any] | None = None) -> pd.DataFrame:
            from vpcframe.serving.topk import topk_frame

            top_k = int((params or {}).get("top_k") or self.meta.get("top_k", DEFAULT_TOP_K))
            return topk_frame(self.logits(model_input), self.classes, top_k)


def trace_network(model, example: np.ndarray):
    """TorchScript of ``model`` (a ``PlaceClassifier``, moved to the CPU, left in eval mode)
    traced on the uint8 ``example``, outside Lightning (tracing it whole asks for its Trainer)."""
    import torch

    class Forward(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.backbone, self.head = model.backbone, model.head  # the parameters

        def forward(self, images: torch.Tensor) -> torch.Tensor:
            return model(images)

    model.cpu().eval()
    with torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TracerWarnings of shape checks (fixed S × S input)
        return torch.jit.trace(Forward().eval(), torch.from_numpy(np.ascontiguousarray(example)),
                               check_trace=False)


def save_place_model(path: Path, network, classes: pd.DataFrame, meta: dict[str, Any],
                     example: np.ndarray) -> Path:
    """Write the model folder ``path`` (must not exist) with the ``(b, S, S, 3)`` uint8 input
    example and a signature (uint8 tensor ``(-1, -1, -1, 3)`` in, the top-k table out)."""
    import tempfile

    import torch
    from mlflow.models import ModelSignature, infer_signature
    from mlflow.types import ParamSchema, ParamSpec, Schema, TensorSpec

    from vpcframe import __version__
    from vpcframe.serving.topk import topk_frame

    top_k = int(meta.setdefault("top_k", DEFAULT_TOP_K))
    with (tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings(),
          _no_copy_progress_bars()):
        warnings.simplefilter("ignore")  # torch.jit's deprecation, MLflow's integer-column hint
        files = {key: Path(tmp) / name for key, name in
                 (("network", NETWORK_FILE), ("classes", CLASSES_FILE), ("meta", META_FILE))}
        torch.jit.save(network, str(files["network"]))
        classes.to_csv(files["classes"], index=False)
        files["meta"].write_text(json.dumps(meta, indent=2, sort_keys=True))
        outputs = infer_signature(topk_frame(np.zeros((1, len(classes))), classes, top_k)).inputs
        signature = ModelSignature(inputs=Schema([TensorSpec(np.dtype(np.uint8), (-1, -1, -1, 3))]),
                                   outputs=outputs,
                                   params=ParamSchema([ParamSpec("top_k", "long", top_k)]))
        mlflow.pyfunc.save_model(
            str(path), python_model=PlaceModel(), artifacts={k: str(v) for k, v in files.items()},
            signature=signature, input_example=(np.ascontiguousarray(example), {"top_k": top_k}),
            # Given, not inferred: inferring loads the model in a subprocess (seconds).
            pip_requirements=[f"vpcframe=={__version__}", f"torch=={version('torch')}",
                              f"mlflow=={mlflow.__version__}", "pandas", "pillow"])
    return Path(path)


@contextlib.contextmanager
def _no_copy_progress_bars():
    """MLflow's artifact progress bars off for the block, unless the user set
    ``MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR`` (then theirs holds); the environment as before after."""
    if PROGRESS_BAR_ENV in os.environ:
        yield
        return
    os.environ[PROGRESS_BAR_ENV] = "false"
    try:
        yield
    finally:
        os.environ.pop(PROGRESS_BAR_ENV, None)
