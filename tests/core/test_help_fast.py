"""``vpcframe --help`` shares Hydra's repository copies within its one process: the printed help
is exactly the one Hydra prints without that, group listing and config included."""

from __future__ import annotations

import os
import subprocess
import sys

RUN = ("import sys; from vpcframe.cli import app, help_fast; {patch}"
       "sys.argv = ['vpcframe', *sys.argv[1:]]; app.main()")


def _help(tmp_path, *args: str, shared: bool) -> str:
    patch = "" if shared else "help_fast.share_repository_copies = lambda: False; "
    env = {**os.environ, "MLFLOW_TRACKING_URI": f"sqlite:///{tmp_path}/m.db"}
    out = subprocess.run([sys.executable, "-c", RUN.format(patch=patch), *args], cwd=tmp_path,
                         capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_help_is_the_one_hydra_prints(tmp_path):
    for args in (("--help",), ("strategy=time_appearance", "--help")):
        fast = _help(tmp_path, *args, shared=True)
        assert "== Configuration groups ==" in fast and "strategy: " in fast
        assert fast == _help(tmp_path, *args, shared=False)


def test_only_the_help_flags_ask_for_it():
    from vpcframe.cli import help_fast

    assert help_fast.wants_app_help(["x=1", "--help"]) and help_fast.wants_app_help(["-h"])
    assert not help_fast.wants_app_help(["--hydra-help"]) and not help_fast.wants_app_help([])
