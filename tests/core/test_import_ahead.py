"""torch and Lightning are imported in a background thread while a job loads its sessions
(vpcframe/training/import_ahead.py): each case in a fresh interpreter, since imports and the
collector's frozen objects are process-wide state."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest


def _run(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_modules_are_imported_in_a_thread_with_the_collector_paused_then_frozen() -> None:
    out = _run("""
        import gc, sys, threading
        from vpcframe.training import import_ahead
        assert "torch" not in sys.modules and gc.get_freeze_count() == 0
        collections = []
        gc.callbacks.append(lambda phase, info: phase == "stop" and collections.append(
            threading.current_thread().name))
        assert import_ahead.start(["torch", "pytorch_lightning"]) is True
        import_ahead.wait()
        assert "torch" in sys.modules and "pytorch_lightning" in sys.modules
        assert "vpcframe-import-ahead" not in collections  # no collection while it imported
        assert gc.isenabled() and gc.get_freeze_count() > 100_000
        assert import_ahead.start(["torch"]) is False  # nothing left to import: no thread
        assert import_ahead.wait() < 0.05
        print("ok")
    """)
    assert out.strip() == "ok"


def test_a_failed_import_ahead_leaves_the_error_to_the_main_thread() -> None:
    out = _run("""
        import gc, sys
        from vpcframe.training import import_ahead
        assert import_ahead.start(["json", "vpcframe_no_such_module", "decimal"]) is True
        import_ahead.wait()
        assert gc.isenabled() and "decimal" not in sys.modules  # stopped at the failure
        try:
            import vpcframe_no_such_module  # noqa: F401
        except ModuleNotFoundError as exc:
            print("main:", exc.name)
    """)
    assert out.strip() == "main: vpcframe_no_such_module"


# Runs the `vpcframe` entry point with an audit hook that records which thread first imports
# torch and Lightning (the import-ahead thread starts as the first stage does: a main thread
# that had imported either before would be the one named).
WRAPPER = """
import json, sys, threading
out = sys.argv[1]
seen = {}
def hook(event, args):
    if event == "import" and args[0] in ("torch", "pytorch_lightning") and args[0] not in seen:
        seen[args[0]] = threading.current_thread().name
sys.addaudithook(hook)
from vpcframe.cli.app import main
sys.argv = ["vpcframe", *sys.argv[2:]]
try:
    main()
finally:
    with open(out, "w") as f:
        json.dump(seen, f)
"""


@pytest.mark.slow
def test_a_job_imports_torch_and_lightning_in_the_background_not_before_its_first_stage(
        tmp_path: Path, shared_cache: Path) -> None:
    """The job's main thread gets to ``[1/7] load sessions`` without torch or Lightning (the
    start-up of issue #25); they are imported by the import-ahead thread, and the job runs
    to its end."""
    out = tmp_path / "imports.json"
    env = {k: v for k, v in os.environ.items() if k != "MLFLOW_TRACKING_URI"}
    outputs = tmp_path / "outputs"
    done = subprocess.run(
        [sys.executable, "-c", WRAPPER, str(out), "dataset=synthetic", "dataset.preset=tiny",
         "trainer.max_epochs=1", "trainer.limit_train_batches=0.25", "plots.enabled=false",
         f"paths.outputs={outputs}", f"paths.cache={shared_cache}"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert "results:" in done.stdout
    seen = json.loads(out.read_text())
    assert seen["torch"] == "vpcframe-import-ahead", seen
    assert seen["pytorch_lightning"] == "vpcframe-import-ahead", seen


def test_the_default_run_is_validated_without_importing_torch() -> None:
    """``load_run`` checks every parameter and the weights (the bundled Lite0 file found, not
    read) before the first stage: torch's import is left to the import-ahead thread."""
    out = _run("""
        import sys
        from hydra import compose, initialize_config_module
        from vpcframe.config.run import load_run
        from vpcframe.config.store import register_configs
        register_configs()
        with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
            cfg = compose(config_name="config", overrides=["paths.outputs=/nonexistent/out"])
        run = load_run(cfg)
        print(type(run.extractor).__name__, "torch" in sys.modules)
    """)
    assert out.strip() == "EfficientNetLite0Extractor False"
