"""The ``vpcframe-report`` console script: the paper's Table 1 (and more) from MLflow runs.

Examples::

    vpcframe-report                                  # every finished run of experiment vpcframe
    vpcframe-report --parent-run 3f2c...             # the runs of one sweep, logged to it
    vpcframe-report --group-by strategy --out results/table1
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vpcframe.report.build import ReportOptions, build_report
from vpcframe.report.columns import GROUP_KEYS
from vpcframe.report.runs import ReportError


def _comma_list(text: str) -> list[str]:
    return [key.strip() for key in text.split(",") if key.strip()]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vpcframe-report",
        description="Tables (Markdown, CSV) and plots of finished vpcframe runs read from MLflow: "
                    "Strategy, #Class, top-5 SR, top-1 NSR, Loss (the paper's Table 1), "
                    "top-1 SR, localization median and share within 18 m, then every other "
                    "test/ metric the runs logged (as its metric plugin declares it).",
    )
    parser.add_argument(
        "--tracking-uri", default=None,
        help="MLflow tracking URI (default: $MLFLOW_TRACKING_URI, else "
             "sqlite:///<cwd>/outputs/mlflow.db)",
    )
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--experiment", default="vpcframe",
                        help="experiment name (default: %(default)s)")
    source.add_argument("--parent-run", default=None, metavar="RUN_ID",
                        help="a sweep's parent run: report its child runs and log the report "
                             "to it under report/")
    parser.add_argument(
        "--group-by", type=_comma_list, default=[], metavar="KEYS",
        help="one row per group instead of per run, with mean ± std over the runs (seeds): "
             f"a comma-separated list of {', '.join(GROUP_KEYS)} or run params such as "
             "strategy.n_headings; K, extractor, dataset and every other param that varies "
             "among the runs are added, so runs with different params are never averaged",
    )
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default: outputs/report/<experiment or parent run>)")
    parser.add_argument("--no-plots", action="store_true", help="write the tables only")
    parser.add_argument("--recompute", type=_comma_list, default=[], metavar="METRICS",
                        help="first score the runs again from their predictions.csv and "
                             "test_logits.npy with these metric plugins (comma-separated "
                             "entry-point names) and log the values to them")
    parser.add_argument("--no-log", action="store_true",
                        help="do not log the files to the sweep's parent run")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        options = ReportOptions(
            tracking_uri=args.tracking_uri, experiment=args.experiment,
            parent_run=args.parent_run, group_by=args.group_by, out_dir=args.out,
            plots=not args.no_plots, log_to_parent=not args.no_log,
        )
    except ValueError as exc:
        parser.error(str(exc).replace("group_by", "--group-by", 1))
    try:
        if args.recompute:  # issue #22: vpcframe/serving/recompute.py
            from vpcframe.report.runs import default_tracking_uri
            from vpcframe.serving.recompute import recompute_runs

            recompute_runs(args.tracking_uri or default_tracking_uri(), args.experiment,
                           args.parent_run, args.recompute)
        report = build_report(options)
    except ReportError as exc:
        print(f"vpcframe-report: error: {exc}", file=sys.stderr)
        return 2
    print(report.text)
    print()
    folder = report.files[0].parent
    print(f"wrote {len(report.files)} files to {folder}: "
          + ", ".join(path.name for path in report.files))
    if report.logged_to_run:
        print(f"logged them to run {report.logged_to_run} under report/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
