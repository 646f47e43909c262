"""The torch module of the ``alexnet`` extractor (kept apart so that importing the plugin
does not import torch)."""

from __future__ import annotations

import torch
from torch import nn


class AlexNetTrunk(nn.Module):
    """AlexNet's ``features`` → ``avgpool`` → flatten → ``classifier`` (a prefix of it).

    ``classifier`` holds torchvision's first layers of AlexNet's classifier, with their
    original indices (``classifier.1`` is fc6, ``classifier.4`` is fc7).
    Input: ``(B, 3, H, W)`` normalised images; output ``(B, 4096)``.
    """

    def __init__(self, features: nn.Module, avgpool: nn.Module, classifier: nn.Sequential) -> None:
        super().__init__()
        self.features = features
        self.avgpool = avgpool
        self.classifier = classifier

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.avgpool(self.features(x))
        return self.classifier(torch.flatten(x, 1))
