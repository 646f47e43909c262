"""One process timing training steps of the K=100 EfficientNet-Lite0 classifier at 128²
(random weights, as fast as the ImageNet ones; batch 32 uint8 images; AdamW), for the benches
that compare how processes are set up (``bench_threads.py``, ``bench_allocator.py``).

Usage::

    python bench/step_worker.py THREADS STEPS [--wait] [--allocator POLICY]

``--allocator`` applies ``trainer.allocator``'s policy (``vpcframe/training/allocator.py``)
after torch is imported, before the model is built, as a job does. After two warm-up steps,
``--wait`` prints ``READY`` and waits for a line on stdin (so that several workers start timing
together). The last line printed is JSON: ``seconds`` (all timed steps), ``seconds_per_step``,
``images`` (timed), ``faults_per_step`` (minor page faults), ``rss_gib`` (peak RSS) and
``allocator`` (what the policy did, ``null`` without ``--allocator``).
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
import warnings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("threads", type=int)
    parser.add_argument("steps", type=int)
    parser.add_argument("--wait", action="store_true")
    parser.add_argument("--allocator", default=None)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    import numpy as np
    import torch

    torch.set_num_threads(args.threads)
    allocator = None
    if args.allocator:
        from vpcframe.training.allocator import apply_allocator_policy

        allocator = apply_allocator_policy(args.allocator)
    from vpcframe.config.schema import ModelConfig
    from vpcframe.stages.finetune import build_classifier
    from vpcframe.testing import create_plugin

    extractor = create_plugin("extractor", "efficientnet_lite0", weights="none", image_size=128)
    model = build_classifier(extractor, 100, ModelConfig(), augment=False).train()
    optimizer = torch.optim.AdamW(model.parameters(), 1e-3)
    rng = np.random.default_rng(0)
    images = torch.from_numpy(rng.integers(0, 256, (32, 128, 128, 3), dtype=np.uint8))
    labels = torch.from_numpy(rng.integers(0, 100, 32))

    def step() -> None:
        optimizer.zero_grad()
        torch.nn.functional.cross_entropy(model(images), labels).backward()
        optimizer.step()

    step()
    step()
    if args.wait:
        print("READY", flush=True)
        sys.stdin.readline()
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    start = time.perf_counter()
    for _ in range(args.steps):
        step()
    seconds = time.perf_counter() - start
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - faults
    rss_gib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 ** 2  # KiB -> GiB
    print(json.dumps({"seconds": seconds, "seconds_per_step": seconds / args.steps,
                      "images": 32 * args.steps, "faults_per_step": faults / args.steps,
                      "rss_gib": rss_gib, "allocator": allocator}), flush=True)


if __name__ == "__main__":
    main()
