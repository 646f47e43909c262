"""Reading a sweep back from MLflow (shared by the scale tests)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mlflow.entities import Run
from mlflow.tracking import MlflowClient

from vpcframe.tracking import names


@dataclass
class Sweep:
    """A sweep read back: its parent run and the parent's children."""

    client: MlflowClient
    parent: Run
    children: list[Run]


def sweeps(uri: str, experiment: str = "vpcframe") -> list[Sweep]:
    """Every sweep of ``experiment`` (oldest first) with its children; asserts that every run
    of the experiment is either a sweep parent or the child of one."""
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name(experiment)
    assert exp is not None, f"no experiment {experiment!r} at {uri}"
    runs = client.search_runs([exp.experiment_id], max_results=1000,
                              order_by=["attributes.start_time ASC"])
    parents = [r for r in runs if r.data.tags.get(names.SWEEP_PARENT_TAG) == "true"]
    out = []
    for parent in parents:
        children = [r for r in runs if r.data.tags.get(names.PARENT_RUN_TAG) == parent.info.run_id]
        out.append(Sweep(client, parent, children))
    inside = {r.info.run_id for s in out for r in [s.parent, *s.children]}
    outside = [(r.info.run_name, r.info.status, r.data.tags) for r in runs if r.info.run_id not in inside]
    assert not outside, f"runs outside a sweep: {outside}"
    return out


def only_sweep(uri: str, experiment: str = "vpcframe") -> Sweep:
    found = sweeps(uri, experiment)
    assert len(found) == 1, f"{len(found)} sweeps"
    return found[0]


def assert_all_finished(sweep: Sweep, n_children: int) -> None:
    statuses = [r.info.status for r in sweep.children]
    assert statuses == ["FINISHED"] * n_children, statuses
    assert sweep.parent.info.status == "FINISHED"
    for run in sweep.children:
        assert "test/sr_top5" in run.data.metrics, run.info.run_name
        assert run.data.params["dataset.preset"] == "tiny"


def overlapping(runs: list[Run]) -> bool:
    """Whether two of ``runs`` were running at the same time."""
    spans = sorted((r.info.start_time, r.info.end_time) for r in runs)
    return any(later[0] < earlier[1] for earlier, later in zip(spans, spans[1:]))


def job_logs(outputs: Path) -> list[Path]:
    """The job log files (``vpcframe.log``) of every multirun under ``outputs``."""
    return sorted((outputs / "multiruns").glob("*/*/*/vpcframe.log"))


def sweep_dirs(outputs: Path) -> list[Path]:
    return sorted((outputs / "multiruns").glob("*/*"))
