"""ONNX export of a run's network (``vpcframe-predict --model ... --export onnx``).

The ONNX graph is the pyfunc model's TorchScript network: input ``images``, ``(B, S, S, 3)``
uint8 RGB (S = ``image_size`` of ``model.json``, B free), output ``logits``, ``(B, C)`` float32;
preprocessing (scaling, normalisation) is inside. The class table stays with the MLflow model
(``classes.csv``); docs/PREDICT.md shows how to rank with onnxruntime. Needs ``onnx`` and ``onnxscript``
(the ``[onnx]`` extra: ``pip install 'vpcframe[onnx]'``).
"""

from __future__ import annotations

import warnings
from pathlib import Path

#: ONNX operator set of the export.
OPSET = 18


def export_onnx(place_model, out: Path) -> Path:
    """Write the network of ``place_model`` (a loaded :class:`~vpcframe.serving.pyfunc.PlaceModel`)
    to ``out`` as ONNX; return ``out``. Raises ``RuntimeError`` when ``onnx``/``onnxscript`` are
    missing.

    The TorchScript network is converted to an ``ExportedProgram`` first and exported with
    torch's dynamo exporter: the TorchScript-based exporter drops in-place writes through a view
    (``normalize_images``' channels-last scaling), which gave wrong logits.
    """
    import torch

    try:
        import onnx  # noqa: F401
        import onnxscript  # noqa: F401
    except ImportError as exc:
        raise RuntimeError("ONNX export needs onnx and onnxscript: pip install 'vpcframe[onnx]'"
                           ) from exc
    from torch._export.converter import TS2EPConverter

    size = int(place_model.meta["image_size"])
    example = (torch.zeros((2, size, size, 3), dtype=torch.uint8),)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        program = TS2EPConverter(place_model.network, example).convert()
        torch.onnx.export(program, example, str(out), input_names=["images"],
                          output_names=["logits"], opset_version=OPSET, dynamo=True,
                          external_data=False)
    return out
