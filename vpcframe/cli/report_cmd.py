"""The ``vpcframe-report`` console script: the paper's Table 1 (and more) from MLflow runs.

Examples::

    vpcframe-report                                  # every finished run of experiment vpcframe
    vpcframe-report --parent-run 3f2c... --log       # the runs of one sweep, logged to it
    vpcframe-report --group-by strategy --out results/table1
    vpcframe-report paths.outputs=/data/runs         # the store of `vpcframe paths.outputs=...`
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vpcframe.report.build import ReportOptions, build_report
from vpcframe.report.columns import GROUP_KEYS
from vpcframe.report.runs import ReportError
from vpcframe.tracking.run_location import run_location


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
        help="MLflow tracking URI (default: the one a `vpcframe` run with the same overrides "
             "uses: $MLFLOW_TRACKING_URI, else <paths.outputs>/mlflow.db)",
    )
    # plugins team (#24): the store is found as a run finds it (vpcframe/tracking/run_location.py).
    parser.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                        help="paths.outputs=..., tracking.uri=..., tracking.experiment=...: "
                             "the run overrides that place the store, resolved as vpcframe does")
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
    logging = parser.add_mutually_exclusive_group()
    logging.add_argument("--log", dest="log", action="store_true", default=True,
                         help="log the files to the sweep's parent run under report/, Table 1 "
                              "as its description and <group>/<metric>_mean|_std|_n metrics "
                              "(the default)")
    logging.add_argument("--no-log", dest="log", action="store_false",
                         help="do not log anything to the sweep's parent run")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        # Without overrides the default below is already the run's (cwd/outputs, $MLFLOW_...).
        where = run_location(args.overrides) if args.overrides else None
        experiment = where.experiment if where and any(
            o.startswith("tracking.experiment=") for o in args.overrides) else args.experiment
        out = args.out or (where.outputs / "report" / (args.parent_run or experiment)
                           if where else None)
        options = ReportOptions(
            tracking_uri=args.tracking_uri or (where.tracking_uri if where else None),
            experiment=experiment,
            parent_run=args.parent_run, group_by=args.group_by, out_dir=out,
            plots=not args.no_plots, log_to_parent=args.log,
        )
    except ValueError as exc:
        parser.error(str(exc).replace("group_by", "--group-by", 1))
    try:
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
        print(f"logged them to run {report.logged_to_run} under report/, with Table 1 as its "
              "description and the headline metrics per group")
    return 0


if __name__ == "__main__":
    sys.exit(main())
