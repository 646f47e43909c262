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

from vpcframe.report.results_figures import rounds_figure, world_figure
from vpcframe.report.runs import ReportError, default_tracking_uri, open_client, select_runs
from vpcframe.report.seed_stats import interval
from vpcframe.report.seed_stats import target_label as _target
from vpcframe.tracking.names import SWEEP_PARENT_ENV, SWEEP_PARENT_TAG

log = logging.getLogger(__name__)

#: (column, header, MLflow metric, scale, digits) of the tables.
COLUMNS = (("sr_top1", "SR@1 %", "test/sr_top1", 100, 1), ("sr_top5", "SR@5 %", "test/sr_top5", 100, 1),
           ("nsr_top1", "NSR@1 %", "test/nsr_top1", 100, 2), ("loss", "loss", "test/loss", 1, 2),
           ("loc_median_m", "loc. median m", "test/loc_median_m", 1, 1),
           ("loc_within_10m", "loc. ≤ 10 m %", "test/loc_within_10m", 100, 1),
           ("place_purity", "place purity %", "partition/place_purity", 100, 1))
#: (column, header, MLflow metric, scale, digits) of the round-by-round discovery table: the
#: metric histories (step = round) of the runs with several rounds.
ROUND_COLUMNS = (("sr_top5", "SR@5 %", "test/sr_top5", 100, 1),
                 ("n_classes", "#classes", "partition/n_classes", 1, 1),
                 ("place_purity", "place purity %", "partition/place_purity", 100, 1),
                 ("feature_place_purity", "k-means purity %", "discovery/feature_place_purity",
                  100, 1),
                 ("ari_prev", "ARI vs previous", "discovery/ari_prev", 1, 3))
#: The paper's claims: (claim, better arm, other arm).
CLAIMS = (("location beats time", "location", "time"),
          ("time_appearance beats time", "time_appearance", "time"),
          ("time_appearance beats location", "time_appearance", "location"),
          ("location_appearance beats time", "location_appearance", "time"),
          ("location_appearance beats location", "location_appearance", "location"))
DISCOVERY = (("3 rounds beat 1 (location_appearance)", "location_appearance ×3", "location_appearance"),
             ("3 rounds beat 1 (appearance_graph)", "appearance_graph ×3", "appearance_graph"))


def load_runs(tracking_uri: str, experiment: str, parent_runs: Sequence[str] = ()) -> pd.DataFrame:
    """One row per finished run: ``run_id``, ``world``, ``strategy``, ``arm``, ``target``
    (``class_target.n_classes``), ``seed``, ``rounds``, ``warm``, ``epochs``, ``n_classes``,
    ``hours`` (run duration) and the :data:`COLUMNS` metrics (NaN where a run did not log one).

    ``arm``: the strategy, `` ×R`` with R > 1 discovery rounds, `` warm`` with
    ``discovery.warm_start``, and ``, E ep`` when the runs do not all train the same epochs."""
    client = open_client(tracking_uri)
    selections = [select_runs(client, experiment, p) for p in parent_runs] if parent_runs \
        else [select_runs(client, experiment)]
    rows = []
    for run_id in pd.concat([s.runs for s in selections])["run_id"].drop_duplicates():
        run = client.get_run(run_id)
        p, m = run.data.params, run.data.metrics
        rounds = int(p.get("discovery.rounds", "1"))
        warm = rounds > 1 and p.get("discovery.warm_start", "False").lower() == "true"
        row = {"run_id": run_id, "strategy": p.get("strategy.name", "?"), "rounds": rounds,
               "warm": warm, "epochs": _number(p.get("trainer.max_epochs")),
               "world": p.get("dataset.preset", p.get("dataset.name", "?")),
               "arm": p.get("strategy.name", "?") + (f" ×{rounds}" if rounds > 1 else "")
               + (" warm" if warm else ""),
               "target": _number(p.get("class_target.n_classes")), "seed": _number(p.get("seed")),
               "n_classes": m.get("partition/n_classes", math.nan),
               "hours": ((run.info.end_time or run.info.start_time) - run.info.start_time) / 3.6e6}
        row.update({c[0]: m.get(c[2], math.nan) * c[3] for c in COLUMNS})
        rows.append(row)
    runs = pd.DataFrame(rows)
    if not runs.empty and runs["epochs"].nunique() > 1:  # the arms differ in epochs: say so
        runs["arm"] = [f"{arm}, {epochs:g} ep" for arm, epochs in zip(runs["arm"], runs["epochs"])]
    return runs


def load_round_history(tracking_uri: str, runs: pd.DataFrame,
                       columns: Sequence[tuple] = ROUND_COLUMNS) -> pd.DataFrame:
    """One row per round of each run of ``runs`` (:func:`load_runs`) with several rounds:
    ``world``, ``strategy``, ``arm``, ``warm``, ``epochs``, ``target``, ``seed``, ``round`` and
    the ``columns`` values ((column, header, metric, scale, digits), default
    :data:`ROUND_COLUMNS`) read from the metric histories (NaN where a round has none, e.g.
    ``ari_prev`` of round 1)."""
    several = runs[runs["rounds"] > 1] if "rounds" in runs else runs.iloc[:0]
    if several.empty:
        return pd.DataFrame()
    client = open_client(tracking_uri)
    rows = []
    for run in several.itertuples(index=False):
        values: dict[int, dict[str, float]] = {r: {} for r in range(1, int(run.rounds) + 1)}
        for column, _, metric, scale, _ in columns:
            for point in client.get_metric_history(run.run_id, metric):
                if point.step in values:
                    values[point.step][column] = point.value * scale
        for index, found in values.items():
            rows.append({"world": run.world, "strategy": run.strategy, "arm": run.arm,
                         "warm": bool(run.warm), "epochs": run.epochs, "target": run.target,
                         "seed": run.seed, "round": index,
                         **{c[0]: found.get(c[0], math.nan) for c in columns}})
    return pd.DataFrame(rows)


def rounds_table(history: pd.DataFrame) -> str:
    """Markdown table: one row per (world, class count, arm, round), mean ± 95 % CI over seeds."""
    if history.empty:
        return "(no run with several discovery rounds)"
    head = ["world", "classes (target)", "strategy", "round", "seeds", *[c[1] for c in ROUND_COLUMNS]]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (world, target, arm, index), g in history.groupby(["world", "target", "arm", "round"],
                                                          dropna=False, sort=True):
        cells = [str(world), _target(target), arm, str(int(index)), str(len(g)),
                 *[_pm(g[c[0]], c[4]) for c in ROUND_COLUMNS]]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def rounds_claims_table(history: pd.DataFrame) -> str:
    """Markdown rows: world, class count, arm, "round R beats round 1" judged from the paired
    (same run) SR@5 differences of each multi-round arm's last and first rounds. Round 1 of an
    R-round run is the 1-round run of the same seed (docs/discovery.md), so this compares the
    two at the cost of one run."""
    lines = ["| world | classes | strategy | claim | SR@5 difference, pp [95 % CI] | verdict |",
             "|---|---|---|---|---|---|"]
    if history.empty:
        return "(no run with several discovery rounds)"
    for (world, target, arm), g in history.groupby(["world", "target", "arm"], dropna=False,
                                                   sort=True):
        last = int(g["round"].max())
        pairs = pd.DataFrame({"seed": g["seed"], "arm": np.where(g["round"] == last, "last",
                                                                np.where(g["round"] == 1, "first", "")),
                              "sr_top5": g["sr_top5"]})
        verdict, text = judge(pairs[pairs["arm"] != ""], "last", "first")
        lines.append(f"| {world} | {_target(target)} | {arm} | round {last} beats round 1 | "
                     f"{text} | **{verdict}** |")
    return "\n".join(lines)


def sweep_wall_hours(tracking_uri: str, experiment: str,
                     parent_runs: Sequence[str] = ()) -> tuple[float, int]:
    """Wall-clock hours of the sweeps that ran the runs, and their number: the summed
    durations of the sweep parent runs (``parent_runs``, else every sweep parent of
    ``experiment``; a resumed sweep has one parent per invocation). ``(nan, 0)`` when none."""
    client = open_client(tracking_uri)
    if parent_runs:
        parents = [client.get_run(run_id) for run_id in parent_runs]
    else:
        found = client.get_experiment_by_name(experiment)
        parents = client.search_runs([found.experiment_id], f"tags.`{SWEEP_PARENT_TAG}` = 'true'",
                                     max_results=1000) if found else []
    ended = [r for r in parents if r.info.end_time]
    if not ended:
        return math.nan, 0
    return sum((r.info.end_time - r.info.start_time) / 3.6e6 for r in ended), len(ended)


def _number(text: str | None) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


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


def arm_changes_table(runs: pd.DataFrame) -> str:
    """Markdown rows: each changed arm of a strategy against its plain arm, at the same world,
    class count and number of rounds — "``arm`` beats ``plain``" judged from the paired (same
    seed) differences of the final SR@5. The plain arm trains cold (no warm start) with the
    fewest epochs of the group; the changed arms are the others (warm start, more epochs).
    An empty string when no group has two arms."""
    lines = ["| world | classes | claim | SR@5 difference, pp [95 % CI] | verdict |",
             "|---|---|---|---|---|"]
    needed = {"strategy", "rounds", "warm", "epochs"}
    if runs.empty or not needed <= set(runs.columns):
        return ""
    keys = ["world", "target", "strategy", "rounds"]
    for (world, target, _, _), g in runs.groupby(keys, dropna=False, sort=True):
        plain = g[~g["warm"].astype(bool) & (g["epochs"] == g["epochs"].min())]["arm"].unique()
        if len(plain) != 1:
            continue
        for arm in sorted(set(g["arm"]) - {plain[0]}):
            verdict, text = judge(g, arm, plain[0])
            lines.append(f"| {world} | {_target(target)} | {arm} beats {plain[0]} | {text} | "
                         f"**{verdict}** |")
    return "\n".join(lines) if len(lines) > 2 else ""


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


def _duration(hours: float) -> str:
    return f"{hours:.2f} h" if hours >= 1 else f"{60 * hours:.1f} min"


def results_page(runs: pd.DataFrame, out: Path, source: str,
                 history: pd.DataFrame | None = None,
                 sweeps: tuple[float, int] = (math.nan, 0)) -> Path:
    """Write the page ``out`` and its figures (``<out stem>_<world>.png`` beside it, and
    ``<out stem>_rounds_<world>.png`` of the multi-round runs).

    ``history``: the rounds of multi-round runs (:func:`load_round_history`), tabulated round
    by round; ``sweeps``: (wall-clock hours, number) of the sweeps (:func:`sweep_wall_hours`).
    """
    out = Path(out)
    if runs.empty:
        raise ReportError("no finished runs for the results page")
    wall_hours, n_sweeps = sweeps
    wall = "" if not n_sweeps else (
        f" The sweep took {_duration(wall_hours)} wall-clock"
        + (f" over {n_sweeps} invocations (a resumed sweep has one parent run per invocation)."
           if n_sweeps > 1 else "."))
    parts = ["# Results: every strategy at equal class counts", "",
             f"Generated by `vpcframe-results` from {source}: {len(runs)} finished runs, "
             f"{runs['seed'].nunique()} seeds. Mean ± 95 % CI (t-interval) over the seeds; "
             "claims are judged from the paired (same seed) SR@5 differences. *Place purity*: "
             "the share of training images within the ground-truth bounds (distance and "
             "heading) of their class's medoid image, i.e. how much each class is one place "
             "as the scoring sees it.", "",
             f"**Compute**: the runs took {_duration(float(runs['hours'].sum()))} in total "
             "(sum of the runs' durations; each job trains with one torch thread, so this is "
             f"close to CPU-hours).{wall}", "",
             "## The paper's claims (Table 1, NCLT)", "", claims_table(runs), "",
             "## Discovery rounds vs one round, at equal class counts", "",
             claims_table(runs, DISCOVERY), ""]
    if history is not None and not history.empty:
        parts += ["### Round by round", "",
                  "Each round of the multi-round runs, from their metric histories: SR@5, the "
                  "class count, the place purity of the round's partition, the place purity of "
                  "plain k-means (no location constraint, as many clusters as classes) on the "
                  "descriptors the round partitioned with (round 1: the pretrained extractor's; "
                  "round r: round r-1's fine-tuned backbone), and the adjusted Rand index of the "
                  "partition against the previous round's.", "", rounds_table(history), "",
                  "The last round against the first, within the same runs (round 1 of a "
                  "multi-round run is the one-round run of its seed):", "",
                  rounds_claims_table(history), ""]
        for world, g in history.groupby("world", sort=True):
            figure = rounds_figure(g, str(world), out.parent / f"{out.stem}_rounds_{world}.png")
            parts += [f"![SR@5 by round, {world}]({figure.name})", ""]
    changes = arm_changes_table(runs)
    if changes:
        parts += ["### Changed arms against the plain arm", "",
                  "Each arm that changes how a strategy's rounds train (warm start, more "
                  "epochs) against the same strategy's plain arm (cold start, fewest epochs), "
                  "at the same world, class count and rounds: the final round's SR@5, paired "
                  "by seed.", "", changes, ""]
    for world, g in runs.groupby("world", sort=True):
        figure = world_figure(g, str(world), out.parent / f"{out.stem}_{world}.png")
        parts += [f"## World `{world}`", "", world_table(g), "", f"![SR@5, {world}]({figure.name})", ""]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(parts))
    return out


def write_page(tracking_uri: str, experiment: str, parent_runs: Sequence[str], out: Path) -> Path:
    """Read the runs (all of ``experiment``, or the children of ``parent_runs``) and write the
    page ``out``; :class:`ReportError` when there is nothing to report."""
    runs = load_runs(tracking_uri, experiment, parent_runs)
    source = f"MLflow experiment `{experiment}`" if not parent_runs else \
        "sweep parent run(s) " + ", ".join(f"`{p}`" for p in parent_runs)
    return results_page(runs, out, source, load_round_history(tracking_uri, runs),
                        sweep_wall_hours(tracking_uri, experiment, parent_runs))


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
            page = write_page(uri, experiment, (), self.out)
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
        print(write_page(args.tracking_uri or default_tracking_uri(), args.experiment,
                         args.parent_run, Path(args.out)))
    except ReportError as exc:
        parser.exit(2, f"vpcframe-results: {exc}\n")
    return 0
