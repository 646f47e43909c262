"""``vpcframe-sync <job folder> [--tracking-uri URI]``: upload what a job kept in
``<job folder>/unsynced/`` when its tracking server died (:mod:`vpcframe.tracking.offline`), in
order (metrics with their timestamps and steps, params, tags, artifacts, then the run's end).
Progress is kept in ``unsynced/done`` (an interrupted sync resumes); once complete the folder
becomes ``synced/``. Exit 0, or 1 with one line (server still down, nothing to sync).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from vpcframe.tracking.offline import JOURNAL_DIR, JOURNAL_FILE
from vpcframe.tracking.redact import MASK


def _replay(client, folder: Path, record: dict) -> None:
    """Make the call ``record`` holds (see :class:`vpcframe.tracking.offline.Journal`)."""
    from mlflow.entities import Metric, Param, RunTag

    op, args = record.pop("op"), record
    if op == "log_batch":
        args["metrics"] = [Metric(**m) for m in args.get("metrics") or []]
        args["params"] = [Param(**p) for p in args.get("params") or []]
        args["tags"] = [RunTag(**t) for t in args.get("tags") or []]
    elif op == "log_artifact":
        args["local_path"] = str(folder / args["local_path"])
    getattr(client, op)(**args)


def sync(job_dir: Path, tracking_uri: str | None = None) -> str:
    """Replay ``job_dir``'s journal; return a one-line summary. Raises ``ValueError`` (no
    journal, a masked URI without ``tracking_uri``) or the tracking error."""
    from mlflow.tracking import MlflowClient

    from vpcframe.tracking.reachability import check_tracking_uri

    folder = Path(job_dir) / JOURNAL_DIR
    journal = folder / JOURNAL_FILE
    if not journal.is_file():
        raise ValueError(f"{job_dir}: no {JOURNAL_DIR}/{JOURNAL_FILE} (nothing to sync)")
    header, *records = [json.loads(line) for line in journal.read_text().splitlines() if line]
    uri = tracking_uri or header["tracking_uri"]
    if MASK in uri:
        raise ValueError(f"the journal's tracking URI {uri} has masked credentials: pass "
                         f"--tracking-uri (credentials in MLFLOW_TRACKING_USERNAME/_PASSWORD)")
    check_tracking_uri(uri)
    client = MlflowClient(uri)
    done_path = folder / "done"
    done = int(done_path.read_text()) if done_path.is_file() else 0
    for index in range(done, len(records)):
        _replay(client, folder, dict(records[index]))
        done_path.write_text(str(index + 1))
    ends = [r["status"] for r in records if r["op"] == "set_terminated"]
    folder.replace(folder.with_name("synced"))
    run_ids = sorted({r["run_id"] for r in records})
    return (f"vpcframe-sync: {len(records)} records of run {', '.join(run_ids)} uploaded to "
            f"{header['tracking_uri']}" + (f"; run ended {ends[-1]}" if ends else ""))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="vpcframe-sync",
        description="Upload what a job kept in <job folder>/unsynced when its tracking server "
                    "stopped answering, and end its MLflow run.")
    parser.add_argument("job_dir", type=Path, help="the job's output folder")
    parser.add_argument("--tracking-uri", help="the server's address (default: the job's)")
    args = parser.parse_args(argv)
    try:
        print(sync(args.job_dir, args.tracking_uri))
    except Exception as exc:  # one line: the server still down, no journal, a bad record
        print(f"vpcframe-sync: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
