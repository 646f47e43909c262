"""torch and Lightning are imported once a job's sessions are loaded, not before its first stage
(vpcframe/training/late_imports.py): each case in a fresh interpreter, since imports and the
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


def test_training_libraries_are_imported_with_the_collector_paused_then_frozen() -> None:
    out = _run("""
        import gc, sys
        from vpcframe.training.late_imports import import_training_libraries
        assert "torch" not in sys.modules and gc.get_freeze_count() == 0
        collections = []
        gc.callbacks.append(lambda phase, info: phase == "stop" and collections.append(
            "torch" in sys.modules))
        assert import_training_libraries(["torch", "pytorch_lightning"]) > 0
        assert "torch" in sys.modules and "pytorch_lightning" in sys.modules
        assert True not in collections  # no collection once torch's import had begun
        assert gc.isenabled() and gc.get_freeze_count() > 100_000
        frozen = gc.get_freeze_count()
        assert import_training_libraries(["torch"]) == 0.0  # nothing left: nothing frozen again
        assert gc.get_freeze_count() == frozen
        print("ok")
    """)
    assert out.strip() == "ok"


def test_a_failed_import_propagates_and_the_collector_is_on_again() -> None:
    out = _run("""
        import gc
        from vpcframe.training.late_imports import import_training_libraries
        try:
            import_training_libraries(["decimal", "vpcframe_no_such_module"])
        except ModuleNotFoundError as exc:
            print("raised:", exc.name, gc.isenabled())
    """)
    assert out.strip() == "raised: vpcframe_no_such_module True"


def test_the_default_run_is_validated_without_importing_torch() -> None:
    """``load_run`` checks every parameter and the weights (the bundled Lite0 file found, not
    read) before the first stage: torch is not imported by then."""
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


# Runs the `vpcframe` entry point with an audit hook that records, for torch and Lightning,
# which function of vpcframe first imported them, and whether the first stage had begun.
WRAPPER = """
import json, logging, sys
out = sys.argv[1]
seen, stages = {}, []
class StageSeen(logging.Handler):
    def emit(self, record):
        if "[1/7] load sessions" in record.getMessage():
            stages.append(1)
def hook(event, args):
    if event == "import" and args[0] in ("torch", "pytorch_lightning") and args[0] not in seen:
        frame, importer = sys._getframe(1), None
        while frame is not None and importer is None:
            if frame.f_globals.get("__name__", "").startswith("vpcframe"):
                importer = f"{frame.f_globals['__name__']}.{frame.f_code.co_name}"
            frame = frame.f_back
        seen[args[0]] = {"by": importer, "after_first_stage": bool(stages)}
sys.addaudithook(hook)
logging.getLogger("vpcframe.pipeline").addHandler(StageSeen())
from vpcframe.cli.app import main
sys.argv = ["vpcframe", *sys.argv[2:]]
try:
    main()
finally:
    with open(out, "w") as f:
        json.dump(seen, f)
"""


@pytest.mark.slow
def test_a_job_imports_torch_and_lightning_after_its_sessions_are_loaded(
        tmp_path: Path, shared_cache: Path) -> None:
    """The job's first stage starts without torch or Lightning (the start-up of issue #25);
    they are imported by the pipeline once the sessions are loaded, and the job runs to its end."""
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
    expected = {"by": "vpcframe.training.late_imports.import_training_libraries",
                "after_first_stage": True}
    assert seen == {"torch": expected, "pytorch_lightning": expected}, seen
