"""The ``vpcframe-predict`` console script: classify image files with a run's model, or export
its network (docs/PREDICT.md).

    vpcframe-predict --model runs:/<id>/model|models:/NAME/1|<job or model folder> IMAGES|FOLDER
                     [--top-k 5] [--out predictions.csv] [--export onnx]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from vpcframe.data.image_io import IMAGE_SUFFIXES

PROG = "vpcframe-predict"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Classify images with a vpcframe "
                                     "run's model (top-k places and positions), or export it.")
    parser.add_argument("--model", required=True, metavar="SOURCE",
                        help="runs:/<id>/model, models:/<name>/<version>, a model or job folder")
    parser.add_argument("images", nargs="*", type=Path, metavar="IMAGE|FOLDER",
                        help=f"files, or folders searched recursively for {'/'.join(IMAGE_SUFFIXES)}")
    parser.add_argument("--top-k", type=int, default=5, help="classes per image (default 5)")
    parser.add_argument("--out", type=Path, default=None,
                        help="output file (default predictions.csv, or model.onnx with --export)")
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--rotate-cw", type=int, default=0, choices=[0, 90, 180, 270],
                        help="rotate images clockwise to upright first, as dataset.rotate_cw does")
    parser.add_argument("--export", choices=["onnx"], default=None,
                        help="write the network in this format instead of predicting")
    parser.add_argument("--tracking-uri", default=None, help="for runs:/ and models:/ (default: "
                        "$MLFLOW_TRACKING_URI, else sqlite:///<cwd>/outputs/mlflow.db)")
    return parser


def resolve_model(source: str, tracking_uri: str | None) -> str:
    """The model folder or MLflow URI of ``source`` (a job folder holds ``model/``); sets the
    tracking URI for URIs. ``ValueError`` naming ``source`` when it is neither."""
    path = Path(source).expanduser()
    if path.is_dir():
        for folder in (path, path / "model"):
            if (folder / "MLmodel").is_file():
                return str(folder.resolve())
        raise ValueError(f"--model {source}: neither a model folder (MLmodel) nor a job folder "
                         f"with model/MLmodel")
    if ":/" not in source:
        raise ValueError(f"--model {source}: no such folder, and not an MLflow model URI "
                         f"(runs:/<id>/model, models:/<name>/<version>)")
    import mlflow

    from vpcframe.report.runs import default_tracking_uri

    mlflow.set_tracking_uri(tracking_uri or default_tracking_uri())
    return source


def image_files(inputs: list[Path]) -> list[Path]:
    """Files as given, folders' image files sorted (recursively); ``ValueError`` naming a
    missing input, or when there is no image."""
    files: list[Path] = []
    for item in inputs:
        if not item.exists():
            raise ValueError(f"{item}: no such file or folder")
        files += sorted(p for p in item.rglob("*") if p.suffix.lower() in IMAGE_SUFFIXES) \
            if item.is_dir() else [item]
    if not files:
        raise ValueError(f"no image ({'/'.join(IMAGE_SUFFIXES)}) in {' '.join(map(str, inputs))}")
    return files


def predict_files(model, files: list[Path], top_k: int, batch_size: int, rotate_cw: int = 0):
    """``(table, number skipped)`` for ``files`` with the loaded pyfunc ``model``; images are
    decoded and resized as the loaders do, a bad one reported on stderr and left out."""
    import pandas as pd
    from tqdm.auto import tqdm

    from vpcframe.data.errors import BadImageError
    from vpcframe.data.image_io import ImageTransform, load_transformed

    transform = ImageTransform(int(model.unwrap_python_model().meta["image_size"]), rotate_cw)
    frames, names, batch, skipped = [], [], [], 0
    for i, path in enumerate(tqdm(files, desc="predict", unit="img")):
        try:
            batch.append(load_transformed(path, transform))
            names.append(str(path))
        except BadImageError as exc:
            print(f"{PROG}: warning: {exc} (skipped)", file=sys.stderr)
            skipped += 1
        if batch and (len(batch) == batch_size or i == len(files) - 1):
            table = model.predict(np.stack(batch), params={"top_k": top_k})
            frames.append(pd.concat([pd.DataFrame({"image": names}), table], axis=1))
            names, batch = [], []
    return (pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()), skipped


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.top_k < 1 or args.batch_size < 1:
        parser.error("--top-k and --batch-size must be integers >= 1")
    try:
        uri = resolve_model(args.model, args.tracking_uri)
        files = [] if args.export else image_files(args.images)
    except ValueError as exc:
        parser.error(str(exc))
    import mlflow.pyfunc

    model = mlflow.pyfunc.load_model(uri)
    if args.export:
        from vpcframe.serving.export import export_onnx

        print(f"wrote {export_onnx(model.unwrap_python_model(), args.out or Path('model.onnx'))}")
        return 0
    table, skipped = predict_files(model, files, args.top_k, args.batch_size, args.rotate_cw)
    out = args.out or Path("predictions.csv")
    table.to_csv(out, index=False)
    print(f"wrote {len(table)} predictions to {out}"
          + (f" ({skipped} bad images skipped)" if skipped else ""))
    return 0 if len(table) else 1


if __name__ == "__main__":
    sys.exit(main())
