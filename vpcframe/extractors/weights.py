"""Finding, loading and identifying network weights, with errors a user can act on.

Three sources exist (``extractor.weights``):

* ``imagenet``: the pretrained file of the network. For torchvision models that is the file the
  torchvision weights API names (e.g. ``alexnet-owt-7be5be79.pth``), looked up first in the torch
  hub cache (``$TORCH_HOME/hub/checkpoints``) and downloaded there only if absent and allowed;
* ``path``: a local state dict (``extractor.weights_path``), read with
  ``torch.load(..., weights_only=True)``;
* ``none``: random initialisation (no file).

Nothing here lets a urllib/socket traceback escape: an unreachable network becomes a
:class:`WeightsUnavailableError` whose message says how to supply the file offline.
"""

from __future__ import annotations

import hashlib
import os
import socket
import urllib.error
import urllib.parse
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # torch is imported where it is used: plugin modules stay light to import
    import torch
    from torch import nn


class WeightsError(RuntimeError):
    """Base of the errors about network weights."""


class WeightsUnavailableError(WeightsError):
    """Pretrained weights are neither cached locally nor downloadable (e.g. offline)."""


class WeightsMismatchError(WeightsError):
    """A state dict does not fit the architecture (missing/unexpected keys, other shapes)."""


class WeightsFileError(WeightsError):
    """A weights file exists but cannot be read as a state dict."""


#: Errors that mean "the network is unreachable or the download broke off".
NETWORK_ERRORS: tuple[type[BaseException], ...] = (
    urllib.error.URLError,  # includes HTTPError
    socket.timeout,
    socket.gaierror,
    ConnectionError,
    TimeoutError,
    OSError,
)

_HASH_MEMO: dict[tuple[str, int, int], str] = {}


def sha256_file(path: str | os.PathLike[str], chunk: int = 1 << 22) -> str:
    """Hex SHA-256 of a file's content, memoised per (path, size, mtime) within the process."""
    p = Path(path).resolve()
    st = p.stat()
    memo_key = (str(p), st.st_size, st.st_mtime_ns)
    if memo_key not in _HASH_MEMO:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for block in iter(lambda: f.read(chunk), b""):
                h.update(block)
        _HASH_MEMO[memo_key] = h.hexdigest()
    return _HASH_MEMO[memo_key]


def file_identity(path: str | os.PathLike[str]) -> dict[str, Any]:
    """JSON-able identity of a weights file: resolved path, size in bytes, SHA-256 of content."""
    p = Path(path).resolve()
    return {"path": str(p), "size": p.stat().st_size, "sha256": sha256_file(p)}


def _unwrap_state_dict(obj: Any, source: str) -> dict[str, torch.Tensor]:
    """Accept a plain state dict, or one nested under ``state_dict``/``model``, optionally with
    the ``module.`` prefix of ``nn.DataParallel``; return ``{name: tensor}``."""
    import torch

    if isinstance(obj, Mapping):
        for wrapper in ("state_dict", "model"):
            inner = obj.get(wrapper)
            if isinstance(inner, Mapping):
                obj = inner
                break
    if not isinstance(obj, Mapping) or not obj:
        raise WeightsFileError(f"{source} does not hold a state dict (a mapping name -> tensor)")
    tensors = {str(k): v for k, v in obj.items() if isinstance(v, torch.Tensor)}
    if len(tensors) != len(obj):
        bad = [str(k) for k, v in obj.items() if not isinstance(v, torch.Tensor)][:5]
        raise WeightsFileError(f"{source} holds non-tensor entries (e.g. {', '.join(bad)})")
    if all(k.startswith("module.") for k in tensors):
        tensors = {k[len("module."):]: v for k, v in tensors.items()}
    return tensors


def load_state_dict_file(path: str | os.PathLike[str], *,
                         what: str = "extractor.weights_path") -> dict[str, torch.Tensor]:
    """Read a state dict saved with ``torch.save`` (CPU tensors; ``weights_only=True``).

    Raises:
        FileNotFoundError: no file at ``path`` (the message names ``what``).
        WeightsFileError: the file is not a loadable state dict.
    """
    import torch

    p = Path(path).expanduser()
    if not p.is_file():
        raise FileNotFoundError(f"{what}: no weights file at {str(p)!r}")
    try:
        obj = torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # pickle/zip errors of a corrupt or foreign file
        raise WeightsFileError(
            f"{what}: cannot read {str(p)!r} as a torch state dict "
            f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
        ) from None
    return _unwrap_state_dict(obj, f"{what} {str(p)!r}")


def _preview(names: Iterable[str], limit: int = 6) -> str:
    names = sorted(names)
    shown = ", ".join(names[:limit])
    return shown + (f", ... ({len(names)} in all)" if len(names) > limit else "")


def apply_state_dict(
    model: nn.Module,
    state: Mapping[str, torch.Tensor],
    *,
    source: str,
    optional_prefixes: tuple[str, ...] = (),
) -> list[str]:
    """Copy ``state`` into ``model``, checking it fits first.

    Every parameter/buffer of ``model`` must be in ``state`` with the same shape, except names
    starting with one of ``optional_prefixes`` (e.g. the ImageNet classifier head, which a
    backbone-only checkpoint may lack) and BatchNorm ``num_batches_tracked`` counters;
    ``state`` must hold no other names.

    Returns:
        The names under ``optional_prefixes`` that ``state`` lacked (left at their initial
        values).

    Raises:
        WeightsMismatchError: listing missing, unexpected and mis-shaped names.
    """
    expected = model.state_dict()
    missing = [k for k in expected if k not in state]
    # BatchNorm's step counter is absent from older checkpoints and unused in eval/fine-tuning.
    missing_required = [
        k for k in missing
        if not k.startswith(optional_prefixes) and not k.endswith("num_batches_tracked")
    ]
    unexpected = [k for k in state if k not in expected]
    misshaped = [
        f"{k} {tuple(state[k].shape)} vs {tuple(expected[k].shape)}"
        for k in expected
        if k in state and tuple(state[k].shape) != tuple(expected[k].shape)
    ]
    if missing_required or unexpected or misshaped:
        parts = []
        if missing_required:
            parts.append(f"missing keys: {_preview(missing_required)}")
        if unexpected:
            parts.append(f"unexpected keys: {_preview(unexpected)}")
        if misshaped:
            parts.append(f"shape mismatch (file vs model): {_preview(misshaped, 3)}")
        raise WeightsMismatchError(
            f"{source} does not fit {type(model).__name__}: " + "; ".join(parts)
        )
    model.load_state_dict(dict(state), strict=False)
    return [k for k in missing if k.startswith(optional_prefixes)]


def hub_checkpoint_dir() -> Path:
    """The folder torchvision downloads weights into and reads them from:
    ``torch.hub.get_dir()/checkpoints`` (``$TORCH_HOME/hub/checkpoints``)."""
    import torch

    return Path(torch.hub.get_dir()) / "checkpoints"


def torchvision_file_name(weights: Any) -> str:
    """The file name a torchvision ``WeightsEnum`` member downloads to (e.g. ``alexnet-owt-7be5be79.pth``)."""
    return os.path.basename(urllib.parse.urlparse(weights.url).path)


def torchvision_state_dict(weights: Any, *, download: bool) -> dict[str, torch.Tensor]:
    """The state dict of a torchvision ``WeightsEnum`` member, offline first.

    The hub cache file (:func:`hub_checkpoint_dir` / :func:`torchvision_file_name`) is read when
    present; otherwise it is downloaded when ``download`` is true.

    Raises:
        WeightsUnavailableError: not cached and the download is disabled or fails; the message
            says how to supply the weights, and carries no network traceback.
        WeightsFileError: the cached file is corrupt (the message says to delete it).
    """
    name = torchvision_file_name(weights)
    cached = hub_checkpoint_dir() / name
    if cached.is_file():
        try:
            return load_state_dict_file(cached, what=f"cached torchvision weights {name}")
        except WeightsFileError as exc:
            raise WeightsFileError(f"{exc}; delete or replace that file "
                                   "(it may be a broken download)") from None
    reason = "downloads are disabled (extractor.download=false)"
    if download:
        try:
            return _unwrap_state_dict(weights.get_state_dict(progress=False, check_hash=False),
                                      f"downloaded {name}")
        except NETWORK_ERRORS as exc:
            detail = getattr(exc, "reason", exc)
            reason = f"the download from {weights.url} failed ({type(detail).__name__}: {detail})"
    raise WeightsUnavailableError(
        f"ImageNet weights {name} are not available: no file {str(cached)!r} and {reason}. "
        "Supply them offline in one of two ways: (1) use a local state dict with "
        "'extractor.weights=path extractor.weights_path=/path/to/state_dict.pth'; or (2) copy "
        f"the torchvision file named {name} into {str(cached.parent)!r} "
        "(the torch hub cache, $TORCH_HOME/hub/checkpoints)."
    ) from None


@dataclass(frozen=True)
class TorchvisionWeights:
    """The ImageNet weights of a torchvision model (a
    :class:`~vpcframe.extractors.network.ImageNetWeights`).

    Attributes:
        name: dotted name of the torchvision weights member, e.g. ``"AlexNet_Weights.IMAGENET1K_V1"``.
    """

    name: str

    def member(self) -> Any:
        """The torchvision ``WeightsEnum`` member."""
        import torchvision.models as tvm

        enum_name, member = self.name.split(".")
        return getattr(getattr(tvm, enum_name), member)

    def state(self, config: Any) -> dict[str, torch.Tensor]:
        """The state dict, from the torch hub cache or downloaded if ``config.download``."""
        return torchvision_state_dict(self.member(), download=config.download)

    def identity(self) -> dict[str, Any]:
        return {
            "provider": "torchvision",
            "weights": self.name,
            "file": torchvision_file_name(self.member()),
        }
