"""Which multi-device launches a job accepts (vpcframe/training/rank_launch.py): ranks spawned
inside the job's process, never a second copy of the job per rank."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from omegaconf import OmegaConf

from vpcframe.training.rank_launch import check_rank_launch, cluster_plugins, device_count


def trainer(devices, strategy="auto"):
    return SimpleNamespace(devices=devices, strategy=strategy)


@pytest.mark.parametrize("devices, count", [(1, 1), (4, 4), ("2", 2), ("0,1,3", 3), ([0, 1], 2),
                                            (OmegaConf.create([2, 3]), 2), ("auto", None),
                                            (-1, None), ("-1", None), (True, None)])
def test_device_count(devices, count):
    assert device_count(devices) == count


@pytest.mark.parametrize("devices, strategy", [(1, "auto"), (1, "ddp"), ("auto", "ddp"),
                                               (2, "ddp_spawn"), ([0, 1], "ddp_fork"),
                                               (2, "ddp_spawn_find_unused_parameters_true"),
                                               (2, "dp"), (4, "ddp_notebook")])
def test_one_process_or_ranks_spawned_inside_it_pass(devices, strategy):
    check_rank_launch(trainer(devices, strategy), environ={})


@pytest.mark.parametrize("devices, strategy", [(2, "auto"), (4, "ddp"), ("0,1", "fsdp"),
                                               ([0, 1], "deepspeed_stage_2")])
def test_ranks_started_by_running_the_command_again_are_refused(devices, strategy):
    with pytest.raises(ValueError) as caught:
        check_rank_launch(trainer(devices, strategy), environ={})
    message = str(caught.value)
    assert message.startswith(f"trainer.strategy={strategy} with trainer.devices={devices} ")
    assert "trainer.strategy=ddp_spawn" in message and "\n" not in message


def test_a_job_run_by_several_slurm_tasks_at_once_is_refused():
    with pytest.raises(ValueError, match=r"^this job is one of 2 SLURM tasks started together "
                                         r".*hydra.launcher.tasks_per_node=1"):
        check_rank_launch(trainer(1), environ={"SLURM_STEP_NUM_TASKS": "2", "SLURM_NTASKS": "2"})
    # A batch script with several tasks allocated (SLURM_NTASKS) runs the job once: accepted.
    check_rank_launch(trainer(2, "ddp_spawn"), environ={"SLURM_NTASKS": "4", "SLURM_PROCID": "0"})


def test_spawned_ranks_get_lightnings_environment_not_slurms():
    from lightning_fabric.plugins.environments import LightningEnvironment

    (env,) = cluster_plugins(trainer(2, "ddp_spawn"))
    assert isinstance(env, LightningEnvironment)
    assert cluster_plugins(trainer(1, "auto")) == [] == cluster_plugins(trainer(2, "ddp"))
