"""Dump what the runs under an outputs folder recorded, and compare two dumps (issue #20).

A refactor that must not change results is checked by running the same fixed-seed commands
(:data:`RUNS`: a single run, two discovery rounds, a two-job sweep, in the tiny synthetic world)
before and after it and comparing the dumps byte for byte::

    python bench/compare_runs.py run /tmp/before     # writes /tmp/before-<run>.json
    python bench/compare_runs.py run /tmp/after
    python bench/compare_runs.py compare /tmp/before-single.json /tmp/after-single.json

``dump <outputs> -o file.json`` dumps the runs of any outputs folder.

A dump reads the MLflow store back (``<outputs>/mlflow.db``) and holds, per run (sorted by run
name): its params, its tags, every metric's history (step and value, no timestamps), its
artifacts (path and SHA-256 of the content) and its job folder's ``metrics.json``. What differs
by construction between two invocations is normalised: run ids become ``<run:i>``, the outputs
folder ``<OUT>``, and the tags that hold times, commits or paths are left out
(:data:`VOLATILE_TAGS`). Text artifacts have the outputs folder replaced before hashing.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

#: The fixed-seed runs of ``run``: name -> extra overrides.
RUNS = {"single": [], "rounds": ["strategy=location_appearance", "discovery.rounds=2"],
        "sweep": ["-m", "strategy=time,location"]}
#: The overrides every one of them shares (the tiny world, one epoch).
COMMON = ["dataset=synthetic", "dataset.preset=tiny", "extractor=colorhist", "trainer.max_epochs=1"]

#: Tags whose value is a time, a commit, a user or a host (never the same twice).
VOLATILE_TAGS = ("mlflow.source.git.commit", "mlflow.user", "mlflow.runName",
                 "mlflow.source.type", "mlflow.log-model.history")
#: Artifacts whose content is text (the outputs folder is normalised inside them).
TEXT_SUFFIXES = (".yaml", ".csv", ".json", ".txt", ".md", ".html")


def _normalise(text: str, root: str, ids: dict[str, str]) -> str:
    text = text.replace(root, "<OUT>")
    for run_id, alias in ids.items():
        text = text.replace(run_id, alias)
    return text


def _artifacts(client: Any, run_id: str, root: str, ids: dict[str, str]) -> dict[str, str]:
    from mlflow.artifacts import download_artifacts

    out: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        local = Path(download_artifacts(run_id=run_id, dst_path=tmp,
                                        tracking_uri=client._tracking_client.tracking_uri))
        for path in sorted(p for p in local.rglob("*") if p.is_file()):
            data = path.read_bytes()
            if path.suffix in TEXT_SUFFIXES:
                data = _normalise(data.decode(), root, ids).encode()
            out[str(path.relative_to(local))] = hashlib.sha256(data).hexdigest()
    return out


def dump(outputs: Path) -> dict[str, Any]:
    """The normalised record of every run in ``<outputs>/mlflow.db`` (see the module doc)."""
    from mlflow.tracking import MlflowClient

    outputs = outputs.resolve()
    root = str(outputs)
    client = MlflowClient(tracking_uri=f"sqlite:///{outputs / 'mlflow.db'}")
    runs = [run for exp in client.search_experiments()
            for run in client.search_runs([exp.experiment_id])]
    runs.sort(key=lambda r: (r.info.run_name, r.data.tags.get("vpcframe.overrides", "")))
    ids = {run.info.run_id: f"<run:{i}>" for i, run in enumerate(runs)}
    record = []
    for run in runs:
        run_id = run.info.run_id
        tags = {k: _normalise(v, root, ids) for k, v in sorted(run.data.tags.items())
                if k not in VOLATILE_TAGS}
        metrics = {key: [(m.step, m.value) for m in
                         sorted(client.get_metric_history(run_id, key), key=lambda m: m.step)]
                   for key in sorted(run.data.metrics)}
        job_dir = run.data.tags.get("vpcframe.output_dir")
        metrics_json = None
        if job_dir and (Path(job_dir) / "metrics.json").is_file():
            metrics_json = (Path(job_dir) / "metrics.json").read_text()
        record.append({
            "run": ids[run_id], "name": _normalise(run.info.run_name, root, ids),
            "status": run.info.status,
            "params": {k: _normalise(v, root, ids) for k, v in sorted(run.data.params.items())},
            "tags": tags, "metrics": metrics,
            "artifacts": _artifacts(client, run_id, root, ids),
            "metrics.json": metrics_json,
        })
    return {"runs": record}


def compare(before: dict[str, Any], after: dict[str, Any],
            ignore_tags: tuple[str, ...] = ()) -> list[str]:
    """The differences between two dumps, one line each (empty: identical), leaving out the
    tags ``ignore_tags`` (a change made on purpose, e.g. ``vpcframe.config_hash``)."""
    diffs = []
    for dump_ in (before, after):
        for run in dump_["runs"]:
            for tag in ignore_tags:
                run["tags"].pop(tag, None)
    if len(before["runs"]) != len(after["runs"]):
        diffs.append(f"{len(before['runs'])} runs before, {len(after['runs'])} after")
    for a, b in zip(before["runs"], after["runs"]):
        for field in a:
            if a[field] == b.get(field):
                continue
            if isinstance(a[field], dict):
                for key in sorted(set(a[field]) | set(b[field])):
                    if a[field].get(key) != b[field].get(key):
                        diffs.append(f"{a['name']}: {field}[{key}]: "
                                     f"{a[field].get(key)!r} -> {b[field].get(key)!r}")
            else:
                diffs.append(f"{a['name']}: {field}: {a[field]!r} -> {b.get(field)!r}")
    return diffs


def run_all(prefix: str, only: list[str] | None = None) -> list[Path]:
    """Run :data:`RUNS` into ``<prefix>-<name>/`` (job folders without a time stamp) with the
    ``vpcframe`` of this interpreter's environment and dump each to ``<prefix>-<name>.json``."""
    script = Path(sys.executable).with_name("vpcframe")
    written = []
    for name, extra in RUNS.items():
        if only and name not in only:
            continue
        out = Path(f"{prefix}-{name}").resolve()
        flags = [arg for arg in extra if arg.startswith("-")]  # Hydra's flags come first
        cmd = [str(script), *flags, *COMMON, *[a for a in extra if a not in flags],
               f"paths.outputs={out}", f"hydra.run.dir={out}/job",
               f"hydra.sweep.dir={out}/sweep"]
        print("+", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, env={**os.environ, "MPLBACKEND": "Agg"})
        target = Path(f"{prefix}-{name}.json")
        target.write_text(json.dumps(dump(out), indent=1, sort_keys=True) + "\n")
        written.append(target)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    d = sub.add_parser("dump", help="dump the runs under an outputs folder")
    d.add_argument("outputs", type=Path)
    d.add_argument("-o", "--out", type=Path, required=True)
    r = sub.add_parser("run", help="run the fixed-seed runs and dump each")
    r.add_argument("prefix")
    r.add_argument("only", nargs="*", help=f"some of {', '.join(RUNS)} (default: all)")
    c = sub.add_parser("compare", help="compare two dumps; exit 1 when they differ")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    c.add_argument("--ignore-tag", action="append", default=[],
                   help="a tag changed on purpose (repeatable)")
    args = parser.parse_args(argv)
    if args.command == "run":
        print("\n".join(str(p) for p in run_all(args.prefix, args.only)))
        return 0
    if args.command == "dump":
        args.out.write_text(json.dumps(dump(args.outputs), indent=1, sort_keys=True) + "\n")
        return 0
    diffs = compare(json.loads(args.before.read_text()), json.loads(args.after.read_text()),
                    tuple(args.ignore_tag))
    print("\n".join(diffs) if diffs else "identical")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
