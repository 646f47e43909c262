"""Issue #27 items 1, 8, 9 with real processes: a job SIGKILLed right after a checkpoint that
falls on an epoch's end (the tiny world has 9 batches an epoch, checkpoints every 9 steps),
then resumed, ends exactly as an uninterrupted job (global step, val/loss points, test
metrics); a truncated last checkpoint falls back to the previous one, saying so in one line;
the killed job's RUNNING run is ended FAILED by the next command on the store."""

from __future__ import annotations

import re
import signal

import pytest
from mlflow.tracking import MlflowClient
from reliability_helpers import TINY, run, start

from vpcframe.tracking import owner
from vpcframe.training import verified

pytestmark = pytest.mark.slow

ARGS = [*TINY, "trainer.max_epochs=3", "extractor=colorhist", "plots.enabled=false",
        "trainer.num_threads=1", "trainer.checkpoint_every_n_steps=9"]


def _results(outputs, run_ids=None):
    """Per run (oldest first): status, tags, val/loss points, last train step, test metrics."""
    client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
    exp = client.get_experiment_by_name("vpcframe")
    runs = sorted(client.search_runs([exp.experiment_id]), key=lambda r: r.info.start_time)
    out = []
    for r in runs:
        vals = [(m.step, m.value) for m in client.get_metric_history(r.info.run_id, "val/loss")]
        steps = [m.step for m in client.get_metric_history(r.info.run_id, "train/loss_step")]
        tests = {k: v for k, v in r.data.metrics.items() if k.startswith("test/")}
        out.append((r, sorted(vals), max(steps, default=None), tests))
    return out


@pytest.fixture(scope="module")
def reference(tmp_path_factory, shared_cache):
    outputs = tmp_path_factory.mktemp("ref") / "out"
    job = run(ARGS, outputs, shared_cache)
    assert job.proc.returncode == 0, job.stderr[-3000:]
    ((r, vals, last_step, tests),) = _results(outputs)
    assert len(vals) == 3, vals  # one per epoch
    assert last_step is not None and tests
    return vals, last_step, tests


def _killed_after(step: int, outputs, cache):
    job = start(ARGS, outputs, cache)
    job.wait_for(rf"checkpoint at step {step} \(every_n_steps\)")
    job.send(signal.SIGKILL)
    job.finish(60)
    ((killed, *_),) = _results(outputs)
    assert killed.info.status == "RUNNING"  # nobody could end it
    return killed


def test_sigkill_after_an_epoch_end_checkpoint_resumes_to_the_uninterrupted_metrics(
        tmp_path, shared_cache, reference):
    ref_vals, ref_last_step, ref_tests = reference
    outputs = tmp_path / "out"
    _killed_after(9, outputs, shared_cache)

    resumed = run([*ARGS, "resume=true"], outputs, shared_cache)
    assert resumed.proc.returncode == 0, resumed.stderr[-3000:]
    assert "resuming fit from" in resumed.stdout
    (killed, cut_vals, _, _), (new, vals, last_step, tests) = _results(outputs)
    assert new.info.status == "FINISHED"
    assert last_step == ref_last_step  # the whole third epoch ran (it stopped at 18 before)
    assert sorted(cut_vals + vals) == ref_vals
    assert tests == ref_tests
    # Item 8: the next command on the store ended the killed job's run.
    assert killed.info.status == "FAILED" and owner.STALE_TAG in killed.data.tags
    assert "is gone" in killed.data.tags[owner.STALE_TAG]


def test_truncated_last_checkpoint_falls_back_to_the_previous_one(tmp_path, shared_cache,
                                                                 reference):
    ref_vals, ref_last_step, ref_tests = reference
    outputs = tmp_path / "out"
    _killed_after(18, outputs, shared_cache)
    (folder,) = [p.parent for p in (outputs / "resume").rglob(verified.LAST)]
    last = folder / verified.LAST
    assert (folder / verified.PREVIOUS).is_file()
    data = last.read_bytes()
    last.write_bytes(data[: len(data) // 2])  # what a full disk or a kill leaves

    resumed = run([*ARGS, "resume=true"], outputs, shared_cache)
    assert resumed.proc.returncode == 0, resumed.stderr[-3000:]
    lines = [ln for ln in resumed.stdout.splitlines() if "is damaged" in ln]
    assert len(lines) == 1 and str(last) in lines[0] and "previous.ckpt" in lines[0], lines
    assert "Traceback" not in resumed.stderr and "PytorchStreamReader" not in resumed.stderr
    (_, cut_vals, _, _), (new, vals, last_step, tests) = _results(outputs)
    assert new.info.status == "FINISHED"
    assert last_step == ref_last_step and tests == ref_tests
    # Resumed from step 9: the epoch-2 validation ran again, with the same result.
    assert sorted(set(cut_vals + vals)) == ref_vals


def test_truncated_only_checkpoint_starts_over_in_one_line(tmp_path, shared_cache, reference):
    _, ref_last_step, ref_tests = reference
    outputs = tmp_path / "out"
    _killed_after(9, outputs, shared_cache)
    (last,) = list((outputs / "resume").rglob(verified.LAST))
    last.write_bytes(last.read_bytes()[:1000])

    resumed = run([*ARGS, "resume=true"], outputs, shared_cache)
    assert resumed.proc.returncode == 0, resumed.stderr[-3000:]
    lines = [ln for ln in resumed.stdout.splitlines() if "is damaged" in ln]
    assert len(lines) == 1 and "from scratch" in lines[0] and str(last) in lines[0], lines
    (_, _, _, _), (new, _, last_step, tests) = _results(outputs)
    assert new.info.status == "FINISHED" and last_step == ref_last_step and tests == ref_tests
    assert not re.search(r"resuming fit from", resumed.stdout)


def test_two_resumes_at_once_give_one_finished_run(tmp_path, shared_cache):
    """Of two ``resume=true`` reruns started together, one resumes and the other stops with
    one line naming it (both used to run the fit to a FINISHED run)."""
    outputs = tmp_path / "out"
    _killed_after(9, outputs, shared_cache)
    alias = tmp_path / "out-second"  # the same folder; the helper names its logs after it
    alias.symlink_to(outputs, target_is_directory=True)
    jobs = [start([*ARGS, "resume=true"], where, shared_cache) for where in (outputs, alias)]
    codes = [job.finish(900) for job in jobs]
    assert sorted(codes) == [0, 1], [job.stderr[-2000:] for job in jobs]
    winner, loser = jobs if codes[0] == 0 else jobs[::-1]
    lines = [ln for ln in loser.stderr.splitlines() if ln.startswith("vpcframe: error:")]
    assert len(lines) == 1 and f"process {winner.proc.pid} is already resuming" in lines[0], lines
    assert "resuming fit from" in winner.stdout
    statuses = sorted(r.info.status for r, *_ in _results(outputs))
    assert statuses == ["FAILED", "FAILED", "FINISHED"]  # killed (stale), refused, resumed
