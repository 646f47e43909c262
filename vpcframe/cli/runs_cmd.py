"""The ``vpcframe-runs`` console script: maintenance of the MLflow runs of a store.

    vpcframe-runs cleanup                         # the default store (outputs/mlflow.db)
    vpcframe-runs cleanup --tracking-uri sqlite:////data/exp/mlflow.db

``cleanup`` ends ``FAILED`` the RUNNING runs whose owner process on this host is gone (killed
with SIGKILL, by the OOM killer, a machine that rebooted), tagged with the reason; see
:mod:`vpcframe.tracking.owner`. Every vpcframe job does the same when it starts.
"""

from __future__ import annotations

import argparse
import logging
import sys


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vpcframe-runs", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    cleanup = commands.add_parser(
        "cleanup", help="end FAILED the RUNNING runs whose owner process on this host is gone")
    cleanup.add_argument("--tracking-uri", default=None,
                         help="MLflow tracking URI (default: $MLFLOW_TRACKING_URI, else "
                              "sqlite:///<cwd>/outputs/mlflow.db)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="vpcframe-runs: %(message)s")
    from vpcframe.config.resolvers import sqlite_path
    from vpcframe.report.runs import default_tracking_uri
    from vpcframe.tracking.owner import end_stale_runs
    from vpcframe.tracking.reachability import TrackingUnreachableError, check_tracking_uri
    from vpcframe.tracking.redact import redact_uri

    uri = args.tracking_uri or default_tracking_uri()
    database = sqlite_path(uri)
    if database is not None and not database.is_file():
        print(f"vpcframe-runs: error: no MLflow store at {database} (--tracking-uri)",
              file=sys.stderr)
        return 1
    try:
        check_tracking_uri(uri)
        ended = end_stale_runs(uri)
    except (TrackingUnreachableError, OSError) as exc:
        print(f"vpcframe-runs: error: {exc}", file=sys.stderr)
        return 1
    print(f"{len(ended)} stale run(s) ended FAILED in {redact_uri(uri)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
