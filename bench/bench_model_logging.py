"""Model logging's share of a run's wall time (issue 22: target <= 5 % of the default run).

Runs one job through the ``vpcframe`` console script (the default experiment unless overrides
are given), then reads from its MLflow run the seconds spent tracing, saving, logging (and
registering) the pyfunc model (tag ``vpcframe.model_logging_s``, set by
vpcframe/serving/record.py) and the run's wall time (start to end), and appends a row to
``bench/model_logging.md``.

    python bench/bench_model_logging.py                      # the default run, 2 epochs
    python bench/bench_model_logging.py dataset.preset=tiny extractor=colorhist trainer.max_epochs=1
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mlflow.tracking import MlflowClient

from vpcframe.serving.record import MODEL_SECONDS_TAG
from vpcframe.testing import console_script

OUT = Path(__file__).with_name("model_logging.md")


def main(overrides: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        outputs = Path(tmp) / "outputs"
        started = time.perf_counter()
        subprocess.run([console_script("vpcframe"), *overrides, f"paths.outputs={outputs}"],
                       check=True, cwd=tmp, stdout=subprocess.DEVNULL)
        process_s = time.perf_counter() - started
        client = MlflowClient(f"sqlite:///{outputs}/mlflow.db")
        (run,) = client.search_runs([client.get_experiment_by_name("vpcframe").experiment_id])
    model_s = float(run.data.tags[MODEL_SECONDS_TAG])
    run_s = (run.info.end_time - run.info.start_time) / 1000
    row = (f"| {time.strftime('%Y-%m-%d %H:%M')} | `{' '.join(overrides) or '(default)'}` | "
           f"{run_s:.1f} | {process_s:.1f} | {model_s:.2f} | {100 * model_s / run_s:.1f} % |")
    if not OUT.exists():
        OUT.write_text("# Model logging's share of a run\n\n| when | overrides | run wall s | "
                       "process wall s | model logging s | share of the run |\n"
                       "|---|---|---|---|---|---|\n")
    with OUT.open("a") as f:
        f.write(row + "\n")
    print(row)


if __name__ == "__main__":
    main(sys.argv[1:])
