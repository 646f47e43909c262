"""``vpcframe.api.cached_folder``: a dataset plugin's folder of many files, built once across
processes, never reused half-written or damaged."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from vpcframe.api import CACHED_FOLDER_MANIFEST, cached_folder, content_key, is_cached_folder

KIND, VERSION = "test-folder", 1


def _builder(calls: list[Path], n_files: int = 3):
    def build(tmp: Path) -> dict:
        calls.append(tmp)
        assert tmp.is_dir() and not any(tmp.iterdir()) and tmp.parent.name == "cache"
        (tmp / "sub").mkdir()
        for i in range(n_files):
            (tmp / "sub" / f"{i}.bin").write_bytes(bytes([i]) * (100 + i))
        return {"n_files": n_files}
    return build


def test_built_once_then_reused_with_its_manifest(tmp_path):
    folder, calls = tmp_path / "cache" / "world-a", []
    inputs = {"seed": 3, "size": [2, 1]}
    assert cached_folder(folder, _builder(calls), kind=KIND, version=VERSION, inputs=inputs) == folder
    assert cached_folder(folder, _builder(calls), kind=KIND, version=VERSION, inputs=inputs) == folder
    assert len(calls) == 1 and is_cached_folder(folder, kind=KIND, version=VERSION)
    manifest = json.loads((folder / CACHED_FOLDER_MANIFEST).read_text())
    assert (manifest["kind"], manifest["version"], manifest["n_files"]) == (KIND, VERSION, 3)
    assert manifest["key"] == content_key(inputs) and manifest["inputs"] == inputs
    assert manifest["files"]["sub/2.bin"] == {"size": 102}
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == ["world-a", "world-a.lock"]
    # Another version of the layout is not this entry.
    assert not is_cached_folder(folder, kind=KIND, version=VERSION + 1)


def test_other_inputs_or_a_damaged_file_build_it_again(tmp_path, caplog):
    folder, calls = tmp_path / "cache" / "world", []
    cached_folder(folder, _builder(calls), kind=KIND, version=VERSION, inputs={"seed": 1})
    cached_folder(folder, _builder(calls), kind=KIND, version=VERSION, inputs={"seed": 2})
    assert len(calls) == 2 and "cannot be reused (manifest COMPLETE.json is of key" in caplog.text
    victim = folder / "sub" / "1.bin"
    with open(victim, "r+b") as f:
        f.truncate(10)
    assert not is_cached_folder(folder, kind=KIND, version=VERSION)
    cached_folder(folder, _builder(calls), kind=KIND, version=VERSION, inputs={"seed": 2})
    assert len(calls) == 3 and victim.stat().st_size == 101
    assert "1.bin is truncated or grown" in caplog.text


def test_a_failing_build_leaves_nothing_behind(tmp_path):
    folder = tmp_path / "cache" / "world"

    def build(tmp: Path) -> None:
        (tmp / "half.bin").write_bytes(b"x" * 10)
        raise OSError("No space left on device")

    with pytest.raises(OSError, match="No space left"):
        cached_folder(folder, build, kind=KIND, version=VERSION, inputs={})
    assert not folder.exists()
    assert not [p for p in (tmp_path / "cache").iterdir() if p.name.startswith(".")]


def test_parallel_processes_build_it_once(tmp_path):
    folder, log = tmp_path / "cache" / "world", tmp_path / "builds.txt"
    code = textwrap.dedent(f"""
        import time
        from pathlib import Path
        from vpcframe.api import cached_folder

        def build(tmp):
            with open({str(log)!r}, "a") as f:
                f.write("built\\n")
            time.sleep(1.0)  # the other process arrives while this one builds
            (tmp / "data.bin").write_bytes(b"123")

        print(cached_folder(Path({str(folder)!r}), build, kind="test-folder", version=1,
                            inputs={{"seed": 0}}))
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err for _, err in outs]
    assert [out.strip() for out, _ in outs] == [str(folder)] * 2
    assert log.read_text() == "built\n" and (folder / "data.bin").read_bytes() == b"123"
