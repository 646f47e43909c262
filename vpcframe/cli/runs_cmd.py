"""``vpcframe-runs cleanup [--tracking-uri URI]``: end ``FAILED`` the RUNNING runs whose owner
process on this host is gone (SIGKILL, OOM kill, reboot), tagged with the reason
(:mod:`vpcframe.tracking.owner`). Every vpcframe job does the same when it starts."""

from __future__ import annotations

import argparse
import logging
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="vpcframe-runs", description="MLflow runs of a store")
    cleanup = parser.add_subparsers(dest="command", required=True).add_parser(
        "cleanup", help="end FAILED the RUNNING runs whose owner process on this host is gone")
    cleanup.add_argument("--tracking-uri", default=None, help="MLflow tracking URI (default: "
                         "$MLFLOW_TRACKING_URI, else sqlite:///<cwd>/outputs/mlflow.db)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="vpcframe-runs: %(message)s")
    from vpcframe.config.resolvers import sqlite_path
    from vpcframe.report.runs import default_tracking_uri
    from vpcframe.tracking.owner import end_stale_runs
    from vpcframe.tracking.reachability import TrackingUnreachableError, check_tracking_uri
    from vpcframe.tracking.redact import redact_uri

    uri = args.tracking_uri or default_tracking_uri()
    database = sqlite_path(uri)
    try:
        if database is not None and not database.is_file():
            raise OSError(f"no MLflow store at {database} (--tracking-uri)")
        check_tracking_uri(uri)
        ended = end_stale_runs(uri)
    except (TrackingUnreachableError, OSError) as exc:
        print(f"vpcframe-runs: error: {exc}", file=sys.stderr)
        return 1
    print(f"{len(ended)} stale run(s) ended FAILED in {redact_uri(uri)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
