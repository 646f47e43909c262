"""Hot paths of stages 5 and 6 against bare torch loops, in one process, on the same model.

In ``--rounds`` rounds that run back to back (order alternating each round):

* **fit, bare**: a hand-written loop over a seeded permutation: slice ``(B, S, S, 3)`` uint8
  rows, normalise, forward, cross-entropy, backward, AdamW step (head at ``lr``, backbone at
  0.1 × ``lr``), cosine schedule per step;
* **fit, vpcframe**: :func:`vpcframe.stages.finetune.fine_tune` (Lightning ``fit`` through
  :func:`~vpcframe.stages.finetune.build_trainer`, the checkpoint callback included) with the
  same model, batch, resolution, optimiser and thread count, no validation split, no
  augmentation, no progress bar;
* **predict, bare**: ``head(backbone(normalise(x)))`` under ``torch.inference_mode`` over
  ``eval_batch_size`` slices;
* **predict, vpcframe**: :func:`vpcframe.stages.evaluate.predict_test_logits`.

Each fit starts from the same freshly built model (its build is not timed). Reported:
images/s of each and the ratio vpcframe / bare (median of the per-round paired ratios, and
of the best rounds). Target ≥ 0.90 for both.

Usage::

    python bench/bench_training.py --n 512 --rounds 3 --threads 2 --out bench/training.md
"""

from __future__ import annotations

import argparse
import logging
import math
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from vpcframe.config.schema import DataConfig, ModelConfig, TrainerConfig
from vpcframe.plugins.registry import get_registry
from vpcframe.stages.evaluate import predict_test_logits
from vpcframe.stages.finetune import build_classifier, fine_tune, make_datamodule

MEAN = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
STD = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)


def _normalise(rows: np.ndarray) -> torch.Tensor:
    x = torch.from_numpy(rows).permute(0, 3, 1, 2).float().div_(255.0)
    return (x - MEAN) / STD


def bare_fit(backbone, head, images, labels, batch, lr, epochs, seed) -> float:
    """Seconds of a plain training loop (the one a researcher would write)."""
    params = [{"params": head.parameters(), "lr": lr},
              {"params": backbone.parameters(), "lr": 0.1 * lr}]
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=1e-4)
    steps = epochs * math.ceil(len(images) / batch)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=steps)
    loss_fn = torch.nn.CrossEntropyLoss()
    backbone.train()
    head.train()
    g = torch.Generator().manual_seed(seed)
    t0 = time.perf_counter()
    for _ in range(epochs):
        order = torch.randperm(len(images), generator=g).numpy()
        for i in range(0, len(order), batch):
            idx = np.sort(order[i:i + batch])
            x = _normalise(images[idx])
            y = torch.from_numpy(labels[idx])
            loss = loss_fn(head(backbone(x)), y)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
    return time.perf_counter() - t0


def bare_predict(backbone, head, images, batch) -> tuple[float, np.ndarray]:
    backbone.eval()
    head.eval()
    out = []
    t0 = time.perf_counter()
    with torch.inference_mode():
        for i in range(0, len(images), batch):
            out.append(head(backbone(_normalise(images[i:i + batch]))))
    logits = torch.cat(out).numpy()
    return time.perf_counter() - t0, logits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=512, help="training (and test) images")
    ap.add_argument("--classes", type=int, default=100)
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--eval-batch", type=int, default=128)
    ap.add_argument("--epochs", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="write the markdown table here")
    args = ap.parse_args()
    logging.getLogger("pytorch_lightning").setLevel(logging.ERROR)
    torch.set_num_threads(args.threads)

    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, (args.n, args.size, args.size, 3), dtype=np.uint8)
    labels = rng.integers(0, args.classes, args.n).astype(np.int64)
    extractor = get_registry().create("extractor", {"name": "efficientnet_lite0",
                                                    "image_size": args.size})
    model_cfg = ModelConfig(lr=1e-3, backbone_lr_scale=0.1)
    data_cfg = DataConfig(batch_size=args.batch, eval_batch_size=args.eval_batch, val_fraction=0.0,
                          augment=False)
    trainer_cfg = TrainerConfig(max_epochs=args.epochs, enable_progress_bar=False)

    def fresh():
        torch.manual_seed(0)
        return build_classifier(extractor, args.classes, model_cfg, augment=False)

    rows = []
    for r in range(args.rounds):
        order = ["bare", "vpcframe"] if r % 2 == 0 else ["vpcframe", "bare"]
        res = {}
        for who in order:
            model = fresh()
            if who == "bare":
                res["fit_bare"] = bare_fit(model.backbone, model.head, images, labels, args.batch,
                                           model_cfg.lr, args.epochs, 0)
                res["pred_bare"], res["logits_bare"] = bare_predict(model.backbone, model.head,
                                                                    images, args.eval_batch)
            else:
                dm = make_datamodule(images, labels, images, labels, data_cfg, seed=0)
                with tempfile.TemporaryDirectory() as tmp:
                    t0 = time.perf_counter()
                    fit = fine_tune(model, dm, trainer_cfg, Path(tmp))
                    res["fit_vpc"] = time.perf_counter() - t0
                t0 = time.perf_counter()
                logits = predict_test_logits(fit.model, dm, trainer_cfg)
                res["pred_vpc"] = time.perf_counter() - t0
                # Same weights -> same logits as the bare loop (a check that both ran the model).
                _, ref = bare_predict(fit.model.backbone, fit.model.head, images, args.eval_batch)
                res["pred_maxdiff"] = float(np.abs(logits - ref).max())
        rows.append(res)
        print(f"round {r}: fit bare {res['fit_bare']:.1f}s vpcframe {res['fit_vpc']:.1f}s | "
              f"predict bare {res['pred_bare']:.2f}s vpcframe {res['pred_vpc']:.2f}s "
              f"(max |logit diff| {res['pred_maxdiff']:.1e})", flush=True)

    n_fit = args.n * args.epochs

    def summary(key_bare, key_vpc, n):
        ratios = [row[key_bare] / row[key_vpc] for row in rows]  # throughput ratio vpc / bare
        best = min(row[key_bare] for row in rows) / min(row[key_vpc] for row in rows)
        return (n / min(row[key_bare] for row in rows), n / min(row[key_vpc] for row in rows),
                statistics.median(ratios), best)

    fit_s = summary("fit_bare", "fit_vpc", n_fit)
    pred_s = summary("pred_bare", "pred_vpc", args.n)
    lines = [
        "# Stages 5–6 hot paths vs bare torch loops (`bench/bench_training.py`)",
        "",
        f"EfficientNet-Lite0 (ImageNet weights) at {args.size}², {args.classes} classes, "
        f"{args.n} images, batch {args.batch} (eval {args.eval_batch}), {args.epochs} epoch(s), "
        f"{args.threads} torch threads, {args.rounds} rounds alternating the order; "
        f"{platform.processor() or platform.machine()}, torch {torch.__version__}.",
        "",
        "| path | bare img/s (best) | vpcframe img/s (best) | ratio, median of rounds | ratio of best |",
        "|---|---|---|---|---|",
        f"| fine-tuning (`fit`) | {fit_s[0]:.1f} | {fit_s[1]:.1f} | {fit_s[2]:.3f} | {fit_s[3]:.3f} |",
        f"| test inference | {pred_s[0]:.1f} | {pred_s[1]:.1f} | {pred_s[2]:.3f} | {pred_s[3]:.3f} |",
        "",
        "Per round (seconds):",
        "",
        "| round | fit bare | fit vpcframe | predict bare | predict vpcframe |",
        "|---|---|---|---|---|",
        *[f"| {i} | {r['fit_bare']:.2f} | {r['fit_vpc']:.2f} | {r['pred_bare']:.2f} | {r['pred_vpc']:.2f} |"
          for i, r in enumerate(rows)],
        "",
        f"Command: `python bench/bench_training.py --n {args.n} --rounds {args.rounds} "
        f"--threads {args.threads} --epochs {args.epochs}`",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
