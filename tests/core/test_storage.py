"""The one cache primitive (vpcframe/storage.py): canonical keys, lock and re-check, atomic
writes, manifests that catch a partial or damaged entry."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from vpcframe import storage

REPO = Path(__file__).resolve().parents[2]


def test_key_is_canonical():
    a = {"b": [1, 2.5, "x"], "a": {"z": 0.1 + 0.2, "y": None}}
    b = {"a": {"y": None, "z": 0.30000000000000004}, "b": (1, 2.5, "x")}
    assert storage.canonical_json(a) == storage.canonical_json(b)
    assert storage.canonical_json(a) == '{"a":{"y":null,"z":0.30000000000000004},"b":[1,2.5,"x"]}'
    assert storage.content_key(a) == storage.content_key(b) and len(storage.content_key(a)) == 64
    assert storage.content_key({"x": -0.0}) == storage.content_key({"x": 0.0})
    assert storage.content_key({"x": 1e-320}) != storage.content_key({"x": 0.0})
    assert storage.content_key({"x": 0.1}) != storage.content_key({"x": 0.1000000001})
    assert storage.content_key({"x": 1}) != storage.content_key({"x": 2})


@pytest.mark.parametrize("bad", [{"x": float("nan")}, {"x": float("inf")}, {"x": object()}])
def test_key_refuses_what_is_not_json(bad):
    with pytest.raises(TypeError, match="MyExtractor.fingerprint\\(\\) must be JSON-able"):
        storage.content_key(bad, "MyExtractor.fingerprint()")


def test_atomic_write_leaves_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "entry.bin"
    storage.atomic_write(target, lambda f: f.write(b"old"))

    def failing(f):
        f.write(b"half of the new")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        storage.atomic_write(target, failing)
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["entry.bin"]


def _write_entry(folder: Path, stem: str, value: bytes, inputs: dict) -> None:
    data = folder / f"{stem}.bin"
    storage.atomic_write(data, lambda f: f.write(value))
    storage.write_manifest(folder / f"{stem}.json", kind="test", version=1,
                           key=storage.content_key(inputs), inputs=inputs, files=[data], note="hi")


def _check(folder: Path, stem: str, inputs: dict, version: int = 1):
    return storage.check_manifest(folder / f"{stem}.json", kind="test", version=version,
                                  key=storage.content_key(inputs), inputs=inputs,
                                  data=[folder / f"{stem}.bin"])


def test_manifest_records_and_verifies_the_entry(tmp_path):
    inputs = {"n": 3}
    assert _check(tmp_path, "e", inputs) is None  # no entry at all
    _write_entry(tmp_path, "e", b"0123456789" * 100, inputs)
    meta = _check(tmp_path, "e", inputs)
    assert meta["kind"] == "test" and meta["version"] == 1 and meta["note"] == "hi"
    assert meta["inputs"] == {"n": 3} and meta["key"] == storage.content_key(inputs)
    assert meta["files"]["e.bin"]["size"] == 1000 and len(meta["files"]["e.bin"]["sha256"]) == 64
    with pytest.raises(storage.BrokenEntry, match="inputs differ"):
        storage.check_manifest(tmp_path / "e.json", kind="test", version=1, inputs={"n": 4})
    with pytest.raises(storage.BrokenEntry, match="expected"):
        _check(tmp_path, "e", inputs, version=2)  # an older layout is never misread


def test_truncated_flipped_or_uncommitted_entries_are_broken(tmp_path):
    inputs = {"n": 1}
    _write_entry(tmp_path, "e", b"x" * 5000, inputs)
    data = tmp_path / "e.bin"
    with open(data, "r+b") as f:  # a real truncated file, as a crash mid-copy leaves it
        f.truncate(1234)
    with pytest.raises(storage.BrokenEntry, match="e.bin is truncated or grown: 1234 bytes"):
        _check(tmp_path, "e", inputs)
    _write_entry(tmp_path, "e", b"x" * 5000, inputs)
    data.write_bytes(b"x" * 4999 + b"y")  # same size, other content
    with pytest.raises(storage.BrokenEntry, match="SHA-256"):
        _check(tmp_path, "e", inputs)
    (tmp_path / "e.json").write_text('{"files": {"e.bin"')  # a manifest cut half-way
    with pytest.raises(storage.BrokenEntry, match="unreadable"):
        _check(tmp_path, "e", inputs)
    (tmp_path / "e.json").unlink()
    with pytest.raises(storage.BrokenEntry, match="e.bin has no manifest"):
        _check(tmp_path, "e", inputs)
    _write_entry(tmp_path, "e", b"x", inputs)
    data.unlink()
    with pytest.raises(storage.BrokenEntry, match="e.bin is missing"):
        _check(tmp_path, "e", inputs)


def _get(folder: Path, stem: str, inputs: dict, value: bytes, calls: list, broken: list) -> bytes:
    def load():
        meta = _check(folder, stem, inputs)
        return None if meta is None else (folder / f"{stem}.bin").read_bytes()

    def create():
        calls.append(1)
        _write_entry(folder, stem, value, inputs)
        return value

    return storage.get_or_create(folder / f"{stem}.lock", load, create, on_broken=broken.append)


def test_a_broken_entry_is_recomputed_and_killed_writers_temporaries_removed(tmp_path):
    calls, broken = [], []
    assert _get(tmp_path, "e", {"n": 1}, b"v" * 100, calls, broken) == b"v" * 100
    assert _get(tmp_path, "e", {"n": 1}, b"other", calls, broken) == b"v" * 100  # read, not made
    assert calls == [1] and broken == []
    with open(tmp_path / "e.bin", "r+b") as f:
        f.truncate(10)
    leftover = storage.temporary_path(tmp_path / "e.bin")  # a killed writer's
    leftover.write_bytes(b"half")
    assert _get(tmp_path, "e", {"n": 1}, b"v" * 100, calls, broken) == b"v" * 100
    assert calls == [1, 1] and len(broken) == 1 and "truncated" in broken[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.bin", "e.json", "e.lock"]


CHILD = """
import sys, time
from pathlib import Path
sys.path.insert(0, {tests!r})
from test_storage import _write_entry
from vpcframe import storage
folder = Path({folder!r})
def create():
    (folder / "child-computing").touch()
    time.sleep(1.5)  # the parent asks meanwhile, and must wait for this entry
    _write_entry(folder, "e", b"from the child", {{"n": 1}})
    return b"from the child"
storage.get_or_create(folder / "e.lock", lambda: None, create)
"""


def test_a_second_process_waits_for_the_first_and_reads_its_entry(tmp_path):
    code = textwrap.dedent(CHILD.format(tests=str(Path(__file__).parent), folder=str(tmp_path)))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
    child = subprocess.Popen([sys.executable, "-c", code], env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not (tmp_path / "child-computing").exists():
            assert child.poll() is None, child.stderr.read()
            assert time.monotonic() < deadline, "the child never started computing"
            time.sleep(0.02)
        calls, broken = [], []
        # The fast path finds nothing (the child is still computing); under the lock the entry
        # is there: it is read, not computed again.
        got = _get(tmp_path, "e", {"n": 1}, b"from the parent", calls, broken)
    finally:
        child.wait(60)
    assert child.returncode == 0, child.stderr.read()
    assert got == b"from the child" and calls == [] and broken == []
    assert json.loads((tmp_path / "e.json").read_text())["files"]["e.bin"]["size"] == 14


def test_publish_replaces_a_folder_whole(tmp_path):
    target = tmp_path / "world"
    target.mkdir()
    (target / "old.txt").write_text("old")
    tmp = storage.temporary_path(target)
    tmp.mkdir()
    (tmp / "sub").mkdir()
    (tmp / "sub" / "new.txt").write_text("new")
    storage.publish(tmp, target)
    assert not tmp.exists() and (target / "sub" / "new.txt").read_text() == "new"
    assert not (target / "old.txt").exists()
