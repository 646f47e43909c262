"""Descriptors of the training images from a fine-tuned classifier's backbone.

:class:`FineTunedBackbone` presents the backbone saved in a round's checkpoint as an
:class:`~vpcframe.plugins.contracts.Extractor` whose descriptor model is that backbone (pooled
features, ``(B, F)`` with ``F`` the backbone's feature size) and whose fingerprint holds the
SHA-256 of the checkpoint's backbone tensors. So the ordinary feature cache
(:func:`vpcframe.features.cache.compute_descriptors`) stores round descriptors keyed by the
checkpoint's content: the same weights give the same entry, whatever run or folder made them.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from vpcframe.features.cache import cache_key, compute_descriptors, entry_paths
from vpcframe.plugins.calls import plugin_call
from vpcframe.plugins.contracts import Extractor
from vpcframe.types import Session

#: Prefix of the backbone's tensors in a PlaceClassifier state dict.
BACKBONE_PREFIX = "backbone."


def backbone_state(checkpoint: Path) -> dict[str, torch.Tensor]:
    """The backbone tensors (names without ``backbone.``) of a Lightning checkpoint of
    :class:`~vpcframe.training.module.PlaceClassifier`. Raises ValueError if it has none."""
    state = torch.load(Path(checkpoint), map_location="cpu", weights_only=True)["state_dict"]
    out = {k[len(BACKBONE_PREFIX):]: v for k, v in state.items() if k.startswith(BACKBONE_PREFIX)}
    if not out:
        raise ValueError(f"checkpoint {checkpoint} holds no {BACKBONE_PREFIX}* tensors")
    return out


def state_hash(state: dict[str, torch.Tensor]) -> str:
    """SHA-256 (hex) of a state dict's content: names, dtypes, shapes and bytes, in name order."""
    digest = hashlib.sha256()
    for name in sorted(state):
        tensor = state[name].detach().cpu().contiguous()
        digest.update(json.dumps([name, str(tensor.dtype), list(tensor.shape)]).encode())
        digest.update(tensor.reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()


class FineTunedBackbone(Extractor):
    """``base``'s backbone architecture with ``state`` loaded, used as a descriptor model.

    Preprocessing is ``base``'s; descriptors are ``(B, F)`` float32, ``F`` the backbone's
    feature size (the same contract as an extractor's descriptors).
    """

    def __init__(self, base: Extractor, state: dict[str, torch.Tensor]) -> None:
        super().__init__(base.config)
        self.base = base
        with plugin_call(base, "build_backbone()"):
            backbone, dim = base.build_backbone()
        backbone.load_state_dict(state)
        self._backbone = backbone.eval()
        self._dim = int(dim)
        self.content_hash = state_hash(state)

    @property
    def descriptor_dim(self) -> int:
        return self._dim

    def preprocess(self, images: Any) -> Any:
        return self.base.preprocess(images)

    def build_descriptor_model(self) -> Any:
        return copy.deepcopy(self._backbone).eval()

    def build_backbone(self) -> tuple[Any, int]:
        return copy.deepcopy(self._backbone), self._dim

    def fingerprint(self) -> dict[str, Any]:
        return {"kind": "vpcframe.discovery.fine_tuned_backbone",
                "base": self.base.fingerprint(), "backbone_sha256": self.content_hash}


def checkpoint_descriptors(extractor: Extractor, checkpoint: Path, session: Session,
                           cache_dir: Path, batch_size: int = 32,
                           num_workers: int = 0, engine: str = "auto"
                           ) -> tuple[np.ndarray, dict[str, Any]]:
    """``(N, F)`` float32 descriptors of ``session`` from ``checkpoint``'s backbone (cached),
    and a JSON-able record of where they came from (checkpoint, backbone SHA-256, cache file)."""
    model = FineTunedBackbone(extractor, backbone_state(checkpoint))
    features = compute_descriptors(model, session, Path(cache_dir), batch_size=batch_size,
                                   num_workers=num_workers, engine=engine)
    key, _ = cache_key(model, session)
    npy, _, _ = entry_paths(Path(cache_dir), key)
    record = {"checkpoint": str(checkpoint), "backbone_sha256": model.content_hash,
              "cache_key": key, "cache_file": str(npy), "shape": list(features.shape)}
    return features, record
