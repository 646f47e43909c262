"""Weights sources: ``path`` round trips, mismatches, and ``imagenet`` offline."""

from __future__ import annotations

import socket
import traceback

import pytest
import torch
import torchvision

from vpcframe.extractors.alexnet import AlexNetConfig, AlexNetExtractor
from vpcframe.extractors.efficientnet import EfficientNetLite0Config, EfficientNetLite0Extractor
from vpcframe.extractors.resnet import ResNet18Extractor, ResNetConfig
from vpcframe.extractors.weights import (
    WeightsFileError,
    WeightsMismatchError,
    WeightsUnavailableError,
)


def _saved(tmp_path, model: torch.nn.Module, name: str, drop_prefix: str | None = None):
    state = model.state_dict()
    if drop_prefix:
        state = {k: v for k, v in state.items() if not k.startswith(drop_prefix)}
    path = tmp_path / name
    torch.save(state, path)
    return path, state


def _seeded(builder, seed: int) -> torch.nn.Module:
    torch.manual_seed(seed)
    return builder(weights=None)


def test_alexnet_path_round_trip(tmp_path):
    reference = _seeded(torchvision.models.alexnet, 11).eval()
    path, state = _saved(tmp_path, reference, "alex.pth")
    extractor = AlexNetExtractor(AlexNetConfig(weights="path", weights_path=str(path), image_size=96))
    backbone, _ = extractor.build_backbone()
    for name, tensor in backbone.state_dict().items():
        assert torch.equal(tensor, state[name]), name
    classifier = extractor.build_imagenet_classifier()
    x = extractor.preprocess(torch.randint(0, 256, (2, 96, 96, 3), dtype=torch.uint8))
    with torch.inference_mode():
        assert torch.allclose(classifier(x), reference(x), atol=1e-5)
    fp = extractor.fingerprint()["weights"]
    assert fp["source"] == "path" and fp["size"] == path.stat().st_size and len(fp["sha256"]) == 64


def test_resnet18_path_round_trip_gives_torchvision_penultimate_features(tmp_path):
    reference = _seeded(torchvision.models.resnet18, 12).eval()
    path, _ = _saved(tmp_path, reference, "r18.pth")
    extractor = ResNet18Extractor(ResNetConfig(weights="path", weights_path=str(path), image_size=64))
    model = extractor.build_descriptor_model()
    x = extractor.preprocess(torch.randint(0, 256, (2, 64, 64, 3), dtype=torch.uint8))
    with torch.inference_mode():
        got = model(x)
        expected = torch.flatten(reference.avgpool(
            reference.layer4(reference.layer3(reference.layer2(reference.layer1(
                reference.maxpool(reference.relu(reference.bn1(reference.conv1(x))))))))), 1)
    assert got.shape == (2, 512)
    assert torch.allclose(got, expected, atol=1e-5)


def test_path_fingerprint_changes_with_file_content(tmp_path):
    path, _ = _saved(tmp_path, _seeded(torchvision.models.resnet18, 1), "w.pth")
    cfg = ResNetConfig(weights="path", weights_path=str(path))
    before = ResNet18Extractor(cfg).fingerprint()
    _saved(tmp_path, _seeded(torchvision.models.resnet18, 2), "w.pth")
    after = ResNet18Extractor(cfg).fingerprint()
    assert before["weights"]["sha256"] != after["weights"]["sha256"]


def test_backbone_only_checkpoint_loads_but_cannot_classify(tmp_path):
    path, _ = _saved(tmp_path, _seeded(torchvision.models.alexnet, 3), "trunk.pth",
                     drop_prefix="classifier.6.")
    extractor = AlexNetExtractor(AlexNetConfig(weights="path", weights_path=str(path)))
    assert extractor.build_descriptor_model() is not None
    with pytest.raises(WeightsMismatchError, match="classifier.6"):
        extractor.build_imagenet_classifier()


def test_mismatched_state_dict_names_the_keys(tmp_path):
    path, _ = _saved(tmp_path, _seeded(torchvision.models.resnet18, 4), "r18.pth")
    extractor = AlexNetExtractor(AlexNetConfig(weights="path", weights_path=str(path)))
    with pytest.raises(WeightsMismatchError) as info:
        extractor.build_descriptor_model()
    message = str(info.value)
    assert "extractor.weights_path" in message
    assert "missing keys: classifier.1.bias" in message and "unexpected keys: bn1.bias" in message


def test_wrong_shapes_are_reported(tmp_path):
    state = _seeded(torchvision.models.alexnet, 5).state_dict()
    state["classifier.1.weight"] = torch.zeros(10, 9216)
    path = tmp_path / "bad.pth"
    torch.save(state, path)
    with pytest.raises(WeightsMismatchError, match=r"shape mismatch.*classifier\.1\.weight \(10, 9216\)"):
        AlexNetExtractor(AlexNetConfig(weights="path", weights_path=str(path))).build_backbone()


def test_nested_and_dataparallel_checkpoints_are_accepted(tmp_path):
    model = _seeded(torchvision.models.resnet18, 6)
    wrapped = {"state_dict": {f"module.{k}": v for k, v in model.state_dict().items()}}
    path = tmp_path / "ckpt.pth"
    torch.save(wrapped, path)
    got = ResNet18Extractor(ResNetConfig(weights="path", weights_path=str(path))).build_descriptor_model()
    assert torch.equal(got.conv1.weight, model.conv1.weight)


def test_checkpoint_without_batchnorm_counters_loads(tmp_path):
    model = _seeded(torchvision.models.resnet18, 8)
    state = {k: v for k, v in model.state_dict().items() if not k.endswith("num_batches_tracked")}
    path = tmp_path / "old.pth"
    torch.save(state, path)
    got = ResNet18Extractor(ResNetConfig(weights="path", weights_path=str(path))).build_descriptor_model()
    assert torch.equal(got.bn1.running_var, model.bn1.running_var)


def test_unreadable_file_is_a_weights_file_error(tmp_path):
    path = tmp_path / "junk.pth"
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(WeightsFileError, match="cannot read"):
        ResNet18Extractor(ResNetConfig(weights="path", weights_path=str(path))).ensure_weights()


def test_efficientnet_path_round_trip(tmp_path):
    reference = EfficientNetLite0Extractor(EfficientNetLite0Config(weights="none", init_seed=9))
    path, state = _saved(tmp_path, reference.build_full_model(), "eff.pth")
    extractor = EfficientNetLite0Extractor(EfficientNetLite0Config(weights="path", weights_path=str(path)))
    model = extractor.build_descriptor_model()
    for name, tensor in model.state_dict().items():
        assert torch.equal(tensor, state[name]), name


# -- imagenet, offline ---------------------------------------------------------------------------


@pytest.fixture
def offline(monkeypatch, tmp_path):
    """No network (every socket connect fails) and an empty torch hub cache."""
    calls = []

    def refuse(self, address):
        calls.append(address)
        raise OSError("network disabled by the test")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setenv("TORCH_HOME", str(tmp_path / "torch_home"))
    return calls


def test_imagenet_offline_raises_a_clear_error(offline):
    extractor = AlexNetExtractor(AlexNetConfig())
    with pytest.raises(WeightsUnavailableError) as info:
        extractor.build_descriptor_model()
    exc = info.value
    message = str(exc)
    assert "weights_path" in message and "extractor.weights=path" in message
    assert "alexnet-owt-7be5be79.pth" in message and "torch_home" in message
    assert "Traceback" not in message and "urllib" not in message and "urlopen" not in message
    # No chained network exception is printed with it either.
    assert exc.__cause__ is None and (exc.__context__ is None or exc.__suppress_context__)
    printed = "".join(traceback.format_exception(exc))
    assert "urllib" not in printed and "socket" not in printed


def test_imagenet_without_download_never_touches_the_network(offline):
    extractor = AlexNetExtractor(AlexNetConfig(download=False))
    with pytest.raises(WeightsUnavailableError, match="downloads are disabled"):
        extractor.ensure_weights()
    assert offline == []


def test_imagenet_reads_the_torch_hub_cache_offline(offline, tmp_path):
    model = _seeded(torchvision.models.resnet18, 7)
    checkpoints = tmp_path / "torch_home" / "hub" / "checkpoints"
    checkpoints.mkdir(parents=True)
    extractor = ResNet18Extractor(ResNetConfig())
    torch.save(model.state_dict(), checkpoints / extractor.fingerprint()["weights"]["file"])
    got = extractor.build_descriptor_model()
    assert torch.equal(got.layer1[0].conv1.weight, model.layer1[0].conv1.weight)
    assert offline == []


# -- check_weights: what a run calls before its first stage ---------------------------------------


def test_check_weights_finds_a_weights_file_and_leaves_reading_it_to_first_use(tmp_path):
    path = tmp_path / "junk.pth"
    path.write_bytes(b"not a checkpoint")
    extractor = ResNet18Extractor(ResNetConfig(weights="path", weights_path=str(path)))
    extractor.check_weights()  # found; not read
    assert extractor._state_memo is None
    with pytest.raises(WeightsFileError, match="cannot read"):
        extractor.build_backbone()  # the file's content fails where the model is built
    path.unlink()
    with pytest.raises(FileNotFoundError, match=r"extractor\.weights_path: no weights file at"):
        extractor.check_weights()


def test_check_weights_finds_the_bundled_lite0_file_without_reading_it():
    extractor = EfficientNetLite0Extractor(EfficientNetLite0Config())
    extractor.check_weights()
    assert extractor._state_memo is None
    extractor.ensure_weights()
    assert extractor._state_memo is not None


def test_check_weights_resolves_torchvision_weights_at_once(offline):
    extractor = AlexNetExtractor(AlexNetConfig(download=False))
    with pytest.raises(WeightsUnavailableError, match="downloads are disabled"):
        extractor.check_weights()
    assert offline == []
