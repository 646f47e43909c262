"""ONNX export of a run's network (``vpcframe-predict --export onnx``; needs the ``[onnx]``
extra). Input ``images`` ``(B, S, S, 3)`` uint8 RGB, output ``logits`` ``(B, C)`` float32."""

from __future__ import annotations

import warnings
from pathlib import Path


def export_onnx(place_model, out: Path) -> Path:
    """Write the network of a loaded :class:`~vpcframe.serving.pyfunc.PlaceModel` to ``out``.

    Through an ``ExportedProgram`` and torch's dynamo exporter: the TorchScript-based exporter
    drops in-place writes through a view (``normalize_images``' channels-last scaling)."""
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
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        program = TS2EPConverter(place_model.network, example).convert()
        torch.onnx.export(program, example, str(out), input_names=["images"],
                          output_names=["logits"], opset_version=18, external_data=False)
    return Path(out)
