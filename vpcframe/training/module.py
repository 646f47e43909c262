"""The place classifier: a pretrained backbone plus a new K-way linear head."""

from __future__ import annotations

from typing import Callable

import numpy as np
import pytorch_lightning as pl
import torch
from torch import nn

from vpcframe.config.schema import ModelConfig
from vpcframe.training.augment import augment_batch


def freeze_parameters(backbone: nn.Module, prefixes: list[str], freeze_all: bool) -> int:
    """Set ``requires_grad=False`` on backbone parameters whose name starts with a prefix (all
    of them when ``freeze_all``); return how many tensors were frozen. A prefix that matches no
    parameter is an error listing the backbone's top-level module names."""
    names = [name for name, _ in backbone.named_parameters()]
    for prefix in prefixes:
        if not any(name.startswith(prefix) for name in names):
            top = sorted({name.split(".")[0] for name in names})
            raise ValueError(
                f"model.frozen prefix {prefix!r} matches no backbone parameter; "
                f"top-level names are: {', '.join(top)}"
            )
    frozen = 0
    for name, param in backbone.named_parameters():
        if freeze_all or any(name.startswith(p) for p in prefixes):
            param.requires_grad_(False)
            frozen += 1
    return frozen


class PlaceClassifier(pl.LightningModule):
    """Classifies ``(B, H, W, 3)`` uint8 images into ``n_classes`` places.

    ``preprocess`` is the extractor's (uint8 → normalised float ``(B, 3, H, W)``); ``backbone``
    maps that to ``(B, feature_dim)``. With ``channels_last`` (the default) the backbone gets
    its input in channels-last memory format (same shape and values; pass ``False`` for a
    backbone that calls ``.view`` on its activations). Logged: ``train/loss``, ``train/acc``, ``val/loss``,
    ``val/acc``. During ``test`` the logits of every test image are collected in index order
    (:attr:`test_logits`); scoring is left to the metric plugins.
    """

    def __init__(
        self,
        backbone: nn.Module,
        feature_dim: int,
        n_classes: int,
        preprocess: Callable[[torch.Tensor], torch.Tensor],
        model_cfg: ModelConfig,
        augment: bool = True,
        channels_last: bool = True,
    ) -> None:
        super().__init__()
        if n_classes < 1:
            raise ValueError(f"the partition must have at least one class, got {n_classes}")
        self.backbone = backbone
        self.head = nn.Linear(feature_dim, n_classes)
        self.preprocess = preprocess
        self.cfg = model_cfg
        self.augment = augment
        self.channels_last = channels_last
        self.n_classes = n_classes
        freeze_parameters(backbone, list(model_cfg.frozen), model_cfg.freeze_backbone)
        self.criterion = nn.CrossEntropyLoss(label_smoothing=model_cfg.label_smoothing)
        self._test_chunks: list[tuple[torch.Tensor, torch.Tensor]] = []
        self.test_logits: np.ndarray | None = None

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.head(self.backbone(self.network_input(images)))

    def network_input(self, images: torch.Tensor) -> torch.Tensor:
        """``(B, H, W, 3)`` uint8 → the float input of :meth:`network` (preprocessed; augmented
        in training mode with ``augment``)."""
        x = self.preprocess(images)
        if self.training and self.augment:
            x = augment_batch(x)
        if self.channels_last and x.dim() == 4:
            # NHWC memory (same shape): oneDNN's CPU convolutions run ~1.5-1.9x faster on it for
            # EfficientNet-Lite0 at 128² (bench/training.md), and CUDA's with 16-bit precision.
            x = x.contiguous(memory_format=torch.channels_last)
        return x

    def network(self) -> torch.nn.Module:
        """Backbone then head, as one module (what an inference engine exports)."""
        return torch.nn.Sequential(self.backbone, self.head)

    def _step(self, batch, stage: str) -> torch.Tensor:
        images, labels, _ = batch
        logits = self(images)
        loss = self.criterion(logits, labels)
        acc = (logits.argmax(dim=1) == labels).float().mean()
        on_step = stage == "train"
        self.log(f"{stage}/loss", loss, on_step=on_step, on_epoch=True, prog_bar=True,
                 batch_size=len(labels))
        self.log(f"{stage}/acc", acc, on_step=on_step, on_epoch=True, prog_bar=True,
                 batch_size=len(labels))
        return loss

    def training_step(self, batch, batch_idx: int) -> torch.Tensor:
        return self._step(batch, "train")

    def validation_step(self, batch, batch_idx: int) -> None:
        self._step(batch, "val")

    def on_test_epoch_start(self) -> None:
        self._test_chunks = []

    def test_step(self, batch, batch_idx: int) -> None:
        images, _, index = batch
        self._test_chunks.append((index.cpu(), self(images).float().cpu()))

    def on_test_epoch_end(self) -> None:
        index = torch.cat([i for i, _ in self._test_chunks])
        logits = torch.cat([l for _, l in self._test_chunks])
        out = torch.empty_like(logits)
        out[index] = logits
        self.test_logits = out.numpy()
        self._test_chunks = []

    def configure_optimizers(self):
        cfg = self.cfg
        backbone_params = [p for p in self.backbone.parameters() if p.requires_grad]
        groups = [{"params": list(self.head.parameters()), "lr": cfg.lr}]
        if backbone_params and cfg.backbone_lr_scale > 0:
            groups.append({"params": backbone_params, "lr": cfg.lr * cfg.backbone_lr_scale})
        if cfg.optimizer == "sgd":
            optimizer = torch.optim.SGD(groups, lr=cfg.lr, momentum=cfg.momentum,
                                        weight_decay=cfg.weight_decay)
        elif cfg.optimizer == "adam":
            optimizer = torch.optim.Adam(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)
        else:
            optimizer = torch.optim.AdamW(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)
        if cfg.scheduler == "none":
            return optimizer
        if cfg.scheduler == "step":
            scheduler = torch.optim.lr_scheduler.StepLR(optimizer, cfg.step_size_epochs, cfg.gamma)
            return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "epoch"}}
        total = max(int(self.trainer.estimated_stepping_batches), 1)
        scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=total)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "step"}}
