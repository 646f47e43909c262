"""The running job's resume checkpoints: where they live and which one a fit starts from.

Made once a job's run exists (:meth:`vpcframe.tracking.job.Job.begin`, before the first stage)
and handed to the fit (:mod:`vpcframe.training.checkpoints` writes them). It imports neither
torch nor Lightning: a job reaches its first stage without them
(:mod:`vpcframe.training.late_imports`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from vpcframe.config.digest import config_hash
from vpcframe.training import verified

log = logging.getLogger(__name__)

CKPT_NAME = verified.LAST
STATE_NAME = verified.STATE


@dataclass
class JobCheckpoints:
    """The running job's resume checkpoints (made by :func:`configure_job`, passed to
    ``fine_tune``). ``stop_softly``: the process's hook that turns a signal during ``fit`` into
    a stop at the next batch boundary (``vpcframe.cli.signals.stop_softly``, given by the app;
    ``None``: signals are not intercepted)."""

    folder: Path
    resume: bool
    run_id: str | None = None
    explicit: str | None = None
    resumed_from: str | None = field(default=None, init=False)
    _chosen: str | None = field(default=None, init=False, repr=False)
    _lock: Any = field(default=None, init=False, repr=False)
    stop_softly: Callable[[Callable[[], None] | None], None] | None = None

    @property
    def path(self) -> Path:
        return self.folder / CKPT_NAME

    def resume_path(self) -> str | None:
        """The checkpoint ``fit`` should start from (``None``: from scratch). With ``resume``,
        the newest intact one (:func:`vpcframe.training.verified.choose`); decided once. An
        explicit ``trainer.ckpt_path`` exists (checked with the config, ``TrainerConfig``) and
        is verified here."""
        if self.explicit:
            problem = verified.unreadable(Path(self.explicit))
            if problem:
                raise ValueError(f"trainer.ckpt_path={self.explicit!r} cannot be resumed "
                                 f"from: {problem}")
            return self.explicit
        if self.resume and self._chosen is None:
            self._lock = verified.lock_folder(self.folder)  # held until this job is done
            chosen = verified.choose(self.folder)
            self._chosen = str(chosen) if chosen else ""
            if chosen is None:
                _say_why_nothing_to_resume(self.folder)
        return self._chosen or None

    def previous_run(self) -> str | None:
        return verified.read_state(self.folder).get("run_id")


def _say_why_nothing_to_resume(folder: Path) -> None:
    """One line when ``resume`` finds nothing for this config but checkpoints of others."""
    others = [p for p in folder.parent.glob(f"*/{CKPT_NAME}") if p.parent != folder]
    if others:
        log.warning("resume: no checkpoint for this config (%s) but %d for other configs in %s "
                    "(the config changed?): starting the fit from scratch", folder.name,
                    len(others), folder.parent)


def configure_job(resolved: Mapping[str, Any], outputs: Path, ckpt_path: str | None,
                  resume: bool, run_id: str | None,
                  stop_softly: Callable[..., None] | None = None) -> JobCheckpoints:
    """This job's resume folder and policy (``ckpt_path``: ``None``, ``"auto"`` or a file),
    to pass to ``fine_tune``."""
    auto = resume or (ckpt_path or "").strip().lower() == "auto"
    explicit = None if (ckpt_path is None or auto) else str(ckpt_path)
    return JobCheckpoints(Path(outputs) / "resume" / config_hash(resolved), auto, run_id, explicit,
                          stop_softly=stop_softly)


__all__ = ["CKPT_NAME", "STATE_NAME", "JobCheckpoints", "configure_job"]
