"""The job process's garbage-collector policy (vpcframe/cli/interpreter.py), each case in a fresh
interpreter: freezing is process-wide state that must not leak into the test process."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def _run(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_imports_run_without_collections_then_everything_alive_is_frozen() -> None:
    out = _run("""
        import gc
        from vpcframe.cli import interpreter
        collections = []
        gc.callbacks.append(lambda phase, info: phase == "stop" and collections.append(info))
        assert gc.get_freeze_count() == 0
        with interpreter.long_lived_imports():
            assert not gc.isenabled()
            junk = [[i] for i in range(200_000)]  # enough allocations to trigger collections
            import json, decimal  # noqa: F401
        assert gc.isenabled() and collections == []
        frozen = gc.get_freeze_count()
        assert frozen > 200_000, frozen
        print("ok")
    """)
    assert out.strip() == "ok"


def test_second_time_in_a_process_does_nothing() -> None:
    out = _run("""
        import gc
        from vpcframe.cli import interpreter
        with interpreter.long_lived_imports():
            pass
        first = gc.get_freeze_count()
        garbage = [[i] for i in range(50_000)]
        with interpreter.long_lived_imports():
            assert gc.isenabled()  # not paused again
        assert interpreter.freeze_long_lived_objects() is False
        assert gc.get_freeze_count() == first  # later jobs' objects are collected normally
        print("ok")
    """)
    assert out.strip() == "ok"


def test_collector_stays_disabled_if_the_caller_had_disabled_it() -> None:
    out = _run("""
        import gc
        from vpcframe.cli import interpreter
        gc.disable()
        with interpreter.long_lived_imports():
            pass
        assert not gc.isenabled()
        print("ok")
    """)
    assert out.strip() == "ok"


def test_files_left_open_are_still_flushed_at_exit(tmp_path) -> None:
    """Module teardown still deallocates what the job left open: a buffered file that was
    never closed (nor in a cycle) is flushed, as without the freeze."""
    log = tmp_path / "out.txt"
    _run(f"""
        from vpcframe.cli import interpreter
        interpreter.freeze_long_lived_objects()
        handle = open({str(log)!r}, "w")
        handle.write("written, never flushed")
    """)
    assert log.read_text() == "written, never flushed"


def test_exit_freeze_covers_objects_created_during_the_run() -> None:
    out = _run("""
        import atexit, gc
        def check():  # registered before the job's freeze, so it runs after it (LIFO)
            print("frozen", gc.get_freeze_count() >= first + 90_000)
        atexit.register(check)
        from vpcframe.cli import interpreter
        interpreter.freeze_long_lived_objects()
        first = gc.get_freeze_count()
        run_objects = [[i] for i in range(100_000)]
    """)
    assert out.strip() == "frozen True"
