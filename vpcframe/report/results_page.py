"""The results page (``docs/RESULTS.md``, issue #26): the leaderboard's runs read back from the
MLflow store, mean ± 95 % CI over the seeds per world, strategy arm and class count; one figure
per world; the paper's claims judged from the intervals of paired (same seed) differences.

``vpcframe-results --experiment leaderboard --out docs/RESULTS.md`` (or ``--parent-run ID``,
repeatable); :class:`ResultsPageCallback` writes it at the end of ``experiment=leaderboard``.
Verdicts: *reproduced* when the 95 % CI of the difference (claimed better − other, SR@5) is
above 0, *reversed* when below 0, *not reproduced* when it contains 0 (or < 2 seeds).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd
from hydra.experimental.callback import Callback
from scipy import stats

from vpcframe.report.runs import ReportError, default_tracking_uri, open_client, select_runs
from vpcframe.tracking.names import SWEEP_PARENT_ENV, SWEEP_PARENT_TAG

log = logging.getLogger(__name__)

#: (column, header, MLflow metric, scale, digits) of the tables.
COLUMNS = (("sr_top1", "SR@1 %", "test/sr_top1", 100, 1), ("sr_top5", "SR@5 %", "test/sr_top5", 100, 1),
           ("nsr_top1", "NSR@1 %", "test/nsr_top1", 100, 2), ("loss", "loss", "test/loss", 1, 2),
           ("loc_median_m", "loc. median m", "test/loc_median_m", 1, 1),
           ("loc_within_10m", "loc. ≤ 10 m %", "test/loc_within_10m", 100, 1))
#: The paper's claims: (claim, better arm, other arm).
CLAIMS = (("location beats time", "location", "time"),
          ("time_appearance beats time", "time_appearance", "time"),
          ("time_appearance beats location", "time_appearance", "location"),
          ("location_appearance beats time", "location_appearance", "time"),
          ("location_appearance beats location", "location_appearance", "location"))
DISCOVERY = (("3 rounds beat 1 (location_appearance)", "location_appearance ×3", "location_appearance"),
             ("3 rounds beat 1 (appearance_graph)", "appearance_graph ×3", "appearance_graph"))


def load_runs(tracking_uri: str, experiment: str, parent_runs: Sequence[str] = ()) -> pd.DataFrame:
    """One row per finished run: ``world``, ``arm``, ``target`` (``class_target.n_classes``),
    ``seed``, ``n_classes``, ``hours`` (run duration) and the :data:`COLUMNS` metrics."""
    client = open_client(tracking_uri)
    selections = [select_runs(client, experiment, p) for p in parent_runs] if parent_runs \
        else [select_runs(client, experiment)]
    rows = []
    for run_id in pd.concat([s.runs for s in selections])["run_id"].drop_duplicates():
        run = client.get_run(run_id)
        p, m = run.data.params, run.data.metrics
        rounds = int(p.get("discovery.rounds", "1"))
        row = {"world": p.get("dataset.preset", p.get("dataset.name", "?")),
               "arm": p.get("strategy.name", "?") + (f" ×{rounds}" if rounds > 1 else ""),
               "target": _number(p.get("class_target.n_classes")), "seed": _number(p.get("seed")),
               "n_classes": m.get("partition/n_classes", math.nan),
               "hours": ((run.info.end_time or run.info.start_time) - run.info.start_time) / 3.6e6}
        row.update({c[0]: m.get(c[2], math.nan) * c[3] for c in COLUMNS})
        rows.append(row)
    return pd.DataFrame(rows)


def _number(text: str | None) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def interval(values: Sequence[float]) -> tuple[float, float]:
    """Mean and the half-width of its 95 % t-interval (NaN half-width for < 2 values)."""
    x = np.asarray([v for v in values if not math.isnan(v)], dtype=float)
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) < 2:
        return float(x.mean()), math.nan
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))


def _pm(values: Sequence[float], digits: int) -> str:
    mean, half = interval(values)
    if math.isnan(mean):
        return "–"
    return f"{mean:.{digits}f}" + ("" if math.isnan(half) else f" ± {half:.{digits}f}")


def world_table(runs: pd.DataFrame) -> str:
    """Markdown table of one world: one row per (target, arm), mean ± 95 % CI over seeds."""
    head = ["classes (target)", "strategy", "seeds", "#classes", *[c[1] for c in COLUMNS]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (target, arm), g in runs.groupby(["target", "arm"], dropna=False, sort=True):
        cells = [_target(target), arm, str(len(g)), _pm(g["n_classes"], 1),
                 *[_pm(g[c[0]], c[4]) for c in COLUMNS]]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _target(target: float) -> str:
    return "–" if math.isnan(target) else str(int(target))


def judge(runs: pd.DataFrame, better: str, other: str, metric: str = "sr_top5") -> tuple[str, str]:
    """Verdict and interval text of "``better`` beats ``other``" on ``metric``, from the
    differences of runs with the same seed (one world, one class count)."""
    a = runs[runs["arm"] == better].set_index("seed")[metric]
    b = runs[runs["arm"] == other].set_index("seed")[metric]
    diff = (a - b).dropna()
    if len(diff) == 0:
        return "no runs", "–"
    mean, half = interval(list(diff))
    if math.isnan(half):
        return "not reproduced", f"{mean:+.1f} (1 seed, no interval)"
    low, high = mean - half, mean + half
    verdict = "reproduced" if low > 0 else "reversed" if high < 0 else "not reproduced"
    return verdict, f"{mean:+.1f} [{low:+.1f}, {high:+.1f}] ({len(diff)} seeds)"


def claims_table(runs: pd.DataFrame, claims=CLAIMS) -> str:
    """Markdown rows: world, class count, claim, SR@5 difference with its 95 % CI, verdict."""
    lines = ["| world | classes | claim | SR@5 difference, pp [95 % CI] | verdict |",
             "|---|---|---|---|---|"]
    for (world, target), g in runs.groupby(["world", "target"], dropna=False, sort=True):
        for claim, better, other in claims:
            if not {better, other} <= set(g["arm"]):
                continue
            verdict, text = judge(g, better, other)
            lines.append(f"| {world} | {_target(target)} | {claim} | {text} | **{verdict}** |")
    return "\n".join(lines) if len(lines) > 2 else "(no pair of arms to compare in these runs)"


def world_figure(runs: pd.DataFrame, world: str, path: Path) -> Path:
    """SR@5 (mean ± 95 % CI over seeds) against the mean class count, one line per arm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for arm, g in runs.groupby("arm", sort=True):
        pts = [(interval(t["n_classes"])[0], *interval(t["sr_top5"]))
               for _, t in g.groupby("target", dropna=False)]
        pts.sort()
        x, y, e = (np.array(v, dtype=float) for v in zip(*pts))
        ax.errorbar(x, y, yerr=np.nan_to_num(e), marker="o", capsize=3, label=arm)
    ax.set(xlabel="number of classes (mean over seeds)", ylabel="top-5 success rate [%]",
           title=f"world {world}: SR@5, mean ± 95 % CI over seeds")
    ax.set_ylim(0, 100)  # a success rate: CI tails beyond are cut
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def results_page(runs: pd.DataFrame, out: Path, source: str) -> Path:
    """Write the page ``out`` and its figures (``<out stem>_<world>.png`` beside it)."""
    out = Path(out)
    if runs.empty:
        raise ReportError("no finished runs for the results page")
    hours = float(runs["hours"].sum())
    wall = f"{hours:.2f} h" if hours >= 1 else f"{60 * hours:.1f} min"
    parts = ["# Results: every strategy at equal class counts", "",
             f"Generated by `vpcframe-results` from {source}: {len(runs)} finished runs, "
             f"{runs['seed'].nunique()} seeds. Mean ± 95 % CI (t-interval) over the seeds; "
             "claims are judged from the paired (same seed) SR@5 differences.", "",
             f"**Compute**: the runs took {wall} in total (sum of the runs' durations; "
             "each job trains with one torch thread, so this is close to CPU-hours).", "",
             "## The paper's claims (Table 1, NCLT)", "", claims_table(runs), "",
             "## Discovery rounds vs one round, at equal class counts", "",
             claims_table(runs, DISCOVERY), ""]
    for world, g in runs.groupby("world", sort=True):
        figure = world_figure(g, str(world), out.parent / f"{out.stem}_{world}.png")
        parts += [f"## World `{world}`", "", world_table(g), "", f"![SR@5, {world}]({figure.name})", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(parts))
    return out


class ResultsPageCallback(Callback):
    """Hydra callback of ``experiment=leaderboard``: at the end of the multirun, the page of
    every finished run of ``tracking.experiment`` is written to ``out`` (a warning instead when
    there is none)."""

    def __init__(self, out: str) -> None:
        super().__init__()
        self.out = Path(out)

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        uri, experiment = str(config.tracking.uri), str(config.tracking.experiment)
        try:
            page = results_page(load_runs(uri, experiment), self.out,
                                f"MLflow experiment `{experiment}`")
        except ReportError as exc:
            log.warning("no results page: %s", exc)
            return
        client = open_client(uri)
        parent = _latest_sweep_parent(client, experiment)
        if parent:  # this sweep's parent run (maybe ended by now: artifacts can still be logged)
            for path in [page, *sorted(page.parent.glob(f"{page.stem}_*.png"))]:
                client.log_artifact(parent, str(path), "results")
        log.info("results page written to %s%s", page,
                 f" and logged to run {parent} under results/" if parent else "")


def _latest_sweep_parent(client: Any, experiment: str) -> str | None:
    """The newest sweep parent run of ``experiment`` (Hydra runs this callback's end after
    the sweep callback's, which may already have cleared ``VPCFRAME_MLFLOW_PARENT_RUN_ID``)."""
    if os.environ.get(SWEEP_PARENT_ENV):
        return os.environ[SWEEP_PARENT_ENV]
    found = client.get_experiment_by_name(experiment)
    runs = client.search_runs([found.experiment_id], f"tags.`{SWEEP_PARENT_TAG}` = 'true'",
                              order_by=["attributes.start_time DESC"], max_results=1) if found else []
    return runs[0].info.run_id if runs else None


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="vpcframe-results", description=__doc__.split("\n")[0])
    parser.add_argument("--tracking-uri", default=None, help="default: $MLFLOW_TRACKING_URI or "
                        "sqlite:///outputs/mlflow.db")
    parser.add_argument("--experiment", default="leaderboard")
    parser.add_argument("--parent-run", action="append", default=[],
                        help="only the children of this sweep parent run (repeatable)")
    parser.add_argument("--out", "--results", dest="out", default="docs/RESULTS.md")
    args = parser.parse_args(argv)
    try:
        runs = load_runs(args.tracking_uri or default_tracking_uri(), args.experiment,
                         args.parent_run)
        print(results_page(runs, Path(args.out), f"MLflow experiment `{args.experiment}`"))
    except ReportError as exc:
        parser.exit(2, f"vpcframe-results: {exc}\n")
    return 0
