"""The ``vpcframe`` console script: a Hydra app that runs one experiment per job.

    vpcframe                                   # the default experiment
    vpcframe strategy=time strategy.K=100      # any plugin by its entry-point name
    vpcframe -m strategy=time,location seed=0,1   # a sweep (one MLflow parent run)
    vpcframe --cfg job                         # print the composed config
"""

from __future__ import annotations

import logging
import sys
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from vpcframe.config.store import register_configs
from vpcframe.tracking import names
from vpcframe.tracking.params import default_run_name, flatten_config

log = logging.getLogger("vpcframe")


def run_job(cfg: DictConfig) -> float | None:
    """One Hydra job: validate, open the MLflow run, run the experiment, end the run.

    Returns ``test/sr_top5`` (for Hydra sweepers that optimise a value) when it was computed.
    """
    # Imported here, not at the top: `vpcframe --help` / `--cfg job` never load torch or mlflow.
    from vpcframe.pipeline import build_parts, run_experiment
    from vpcframe.tracking.mlflow_run import parent_run_id_from_env, start_job_run

    hydra_cfg = HydraConfig.get()
    job_dir = Path(hydra_cfg.runtime.output_dir)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    parts = build_parts(cfg)  # every parameter checked before the run exists

    overrides = " ".join(hydra_cfg.overrides.task)
    (job_dir / names.CONFIG_ARTIFACT).write_text(OmegaConf.to_yaml(resolved))
    run = start_job_run(
        tracking_uri=str(cfg.tracking.uri),
        experiment=str(cfg.tracking.experiment),
        run_name=cfg.tracking.run_name or default_run_name(resolved),
        tags={names.OVERRIDES_TAG: overrides or "(none)", "vpcframe.output_dir": str(job_dir)},
        parent_run_id=parent_run_id_from_env(),
        artifact_location=cfg.tracking.artifact_location,
    )
    status = "FAILED"
    try:
        run.log_params(flatten_config(resolved))
        run.log_artifact(job_dir / names.CONFIG_ARTIFACT)
        metrics = run_experiment(cfg, parts, job_dir, run)
        status = "FINISHED"
    except KeyboardInterrupt:
        status = "KILLED"
        raise
    except BaseException:
        run.log_text(traceback.format_exc(), "error.txt")
        raise
    finally:
        run.end(status)
    return metrics.get("test/sr_top5")


@hydra.main(version_base="1.3", config_path="pkg://vpcframe.conf", config_name="config")
def _hydra_entry(cfg: DictConfig) -> float | None:
    return run_job(cfg)


def main() -> None:
    """Console-script entry: register plugin configs, then hand over to Hydra."""
    for error in register_configs():
        # Reported, not fatal: only a run that selects the broken plugin fails.
        print(f"vpcframe: warning: {error}", file=sys.stderr)
    _hydra_entry()


if __name__ == "__main__":
    main()
