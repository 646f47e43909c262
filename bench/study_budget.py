"""``experiment=discovery_study`` at equal training: does re-partitioning help, or only the
extra epochs a warm-started backbone accumulates?

A warm-started round r fine-tunes round r-1's backbone, so its backbone has seen r epochs in
all (one a round); round 1 of the ``epochs3`` arm has seen 3, without any re-partitioning.
This pairs, by seed and strategy, chosen (arm, round) cells of the study's metric histories and
judges "A beats B" from the 95 % t-interval of the paired differences, as the results page
does (``vpcframe/report/results_page.py``), for SR@5, SR@1 and the localization median.

Usage::

    python bench/study_budget.py --tracking-uri sqlite:///outputs/mlflow.db \
        --experiment discovery_study --out bench/study_budget.md
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from vpcframe.report.results_page import interval, load_round_history, load_runs

#: (column, header, MLflow metric, scale, digits) as the page's ROUND_COLUMNS, and whether
#: higher is better
METRICS = (("SR@5 %", "SR@5 %", "test/sr_top5", 100, 1, True),
           ("SR@1 %", "SR@1 %", "test/sr_top1", 100, 1, True),
           ("loc. median m", "loc. median m", "test/loc_median_m", 1, 1, False))
#: (label of A, (warm start, epochs a round, round) of A, label of B, the same of B)
PAIRS = (("warm round 3 (3 epochs in all, 2 re-partitions)", (True, 1, 3),
          "epochs3 round 1 (3 epochs, no re-partition)", (False, 3, 1)),
         ("epochs3 round 3", (False, 3, 3), "epochs3 round 1", (False, 3, 1)),
         ("epochs3 round 1 (3 epochs)", (False, 3, 1), "cold round 1 (1 epoch)", (False, 1, 1)),
         ("warm round 3", (True, 1, 3), "cold round 3", (False, 1, 3)))


def judge_pair(values: pd.DataFrame, strategy: str, a: tuple[bool, int, int],
               b: tuple[bool, int, int], column: str, higher_better: bool) -> str:
    """"A beats B" on ``column`` (A, B: warm start, epochs a round, round): mean difference
    A − B [95 % CI] (n seeds) and a verdict."""
    def cell(warm: bool, epochs: int, index: int) -> pd.Series:
        rows = values[(values["strategy"] == strategy) & (values["warm"] == warm)
                      & (values["epochs"] == epochs) & (values["round"] == index)]
        return rows.set_index("seed")[column]
    diff = (cell(*a) - cell(*b)).dropna()
    if len(diff) < 2:
        return f"– ({len(diff)} seeds)"
    mean, half = interval(list(diff))
    low, high = mean - half, mean + half
    if not higher_better:
        low, high = -high, -low  # "beats" = lower distance
    verdict = "A better" if low > 0 else "B better" if high < 0 else "no difference shown"
    return f"{mean:+.1f} [{mean - half:+.1f}, {mean + half:+.1f}] ({len(diff)}): {verdict}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tracking-uri", required=True)
    parser.add_argument("--experiment", default="discovery_study")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    runs = load_runs(args.tracking_uri, args.experiment)
    values = load_round_history(args.tracking_uri, runs, [m[:5] for m in METRICS])
    if values.empty:
        parser.exit(2, f"study_budget.py: no multi-round runs in {args.experiment!r}\n")
    lines = ["# The discovery study at equal training (`bench/study_budget.py`)", "",
             f"From MLflow experiment `{args.experiment}` ({len(runs)} finished runs). Each cell: "
             "mean paired difference A − B over seeds [95 % t-interval] (seeds); localization: "
             "lower is better, so \"A better\" means a shorter median.", "",
             "| strategy | A | B | " + " | ".join(m[0] for m in METRICS) + " |",
             "|---|---|---|" + "---|" * len(METRICS)]
    for strategy in sorted(values["strategy"].unique()):
        for label_a, a, label_b, b in PAIRS:
            cells = [judge_pair(values, strategy, a, b, m[0], m[5]) for m in METRICS]
            lines.append(f"| {strategy} | {label_a} | {label_b} | " + " | ".join(cells) + " |")
    command = " ".join(sys.argv[1:] if argv is None else argv)
    lines += ["", f"Command: `python bench/study_budget.py {command}`", ""]
    text = "\n".join(lines)
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
