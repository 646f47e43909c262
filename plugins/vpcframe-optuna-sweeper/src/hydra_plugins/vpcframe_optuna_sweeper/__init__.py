"""``hydra/sweeper=vpc_optuna``: an Optuna study as a Hydra sweeper (docs/SCALE.md, "Optuna").

No module here uses ``from __future__ import annotations``: Hydra imports them while scanning
its plugins without registering them in ``sys.modules``, which breaks dataclasses then.

Modules: :mod:`.config` (the sweeper's config, registered in Hydra's ConfigStore),
:mod:`.space` (Hydra override syntax to Optuna distributions), :mod:`.study` (storage, study,
trial budget, results and plots), :mod:`.sweeper` (the ask / launch / tell loop),
:mod:`.pruning` (the Lightning callback that reports per-epoch values from the job's process).
Optuna is imported only when a sweep runs, not when Hydra scans its plugins.
"""
