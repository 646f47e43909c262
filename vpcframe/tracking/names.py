"""Names of MLflow tags, params and metrics that vpcframe writes (a public contract: the report,
the MLflow UI and users' scripts read them)."""

#: Experiment tag that makes the MLflow 3 UI open on the training-runs table.
EXPERIMENT_KIND_TAG = "mlflow.experimentKind"
EXPERIMENT_KIND = "custom_model_development"

#: Set by MLflow's own convention on child runs of a sweep.
PARENT_RUN_TAG = "mlflow.parentRunId"
#: ``"true"`` on the parent run that a Hydra multirun sweep creates.
SWEEP_PARENT_TAG = "vpcframe.sweep_parent"
#: The Hydra override string of a job (``strategy=time strategy.K=50``).
OVERRIDES_TAG = "vpcframe.overrides"
VERSION_TAG = "vpcframe.version"
GIT_COMMIT_TAG = "mlflow.source.git.commit"
#: Shown in the UI's "Source" column.
SOURCE_NAME_TAG = "mlflow.source.name"

#: Prefixes of metric keys.
TEST_PREFIX = "test/"
PARTITION_PREFIX = "partition/"

#: Artifact paths inside a run.
CONFIG_ARTIFACT = "config.yaml"
PARTITION_ARTIFACT = "partition.csv"
PARTITION_MAP_ARTIFACT = "plots/partition_map.png"
PER_CLASS_ARTIFACT = "per_class.csv"
PLOTS_FOLDER = "plots"
#: The job folder's copy of the results table (``test/*`` and ``partition/*``).
METRICS_ARTIFACT = "metrics.json"
#: One row per discovery round, and its plot (``discovery.rounds > 1``).
DISCOVERY_HISTORY_ARTIFACT = "discovery.csv"
DISCOVERY_PLOT_ARTIFACT = f"{PLOTS_FOLDER}/discovery.png"
#: Where round r's features came from (``rounds/<r>/descriptors.json``, rounds 2..R).
DESCRIPTORS_ARTIFACT = "descriptors.json"
#: Folder of round r's records and checkpoints: ``rounds/<r>`` (see :func:`round_folder`).
ROUNDS_FOLDER = "rounds"
#: The traceback of a job that crashed.
ERROR_ARTIFACT = "error.txt"

#: Run tag holding the hash of the job's resolved config without its result-neutral keys
#: (``vpcframe/config/digest.py``): ``tracking.skip_completed`` and ``resume`` look it up.
CONFIG_HASH_TAG = "vpcframe.config_hash"
#: Run tag: the id of the interrupted run whose checkpoint this run resumed.
RESUMED_FROM_TAG = "vpcframe.resumed_from_run"
#: Run tag: the job's output folder.
OUTPUT_DIR_TAG = "vpcframe.output_dir"
#: Param of a sweep's parent run: the sweep's command-line overrides.
SWEEP_OVERRIDES_PARAM = "sweep.overrides"

DATA_PREFIX = "data/"
DISCOVERY_PREFIX = "discovery/"

#: The identity of a run (the report's identity columns, the run name): column -> its param.
IDENTITY_COLUMNS = {"strategy": "strategy.name", "K": "strategy.K", "seed": "seed",
                    "extractor": "extractor.name", "dataset": "dataset.name"}


def round_folder(index: int, rounds: int) -> str:
    """Folder of round ``index`` of ``rounds``, relative to the job folder and the run's
    artifacts: ``""`` (the job folder itself) for a single round, else ``rounds/<index>``."""
    return "" if rounds == 1 else f"{ROUNDS_FOLDER}/{index}"

# Comparing runs in the MLflow UI (docs/TRACKING.md, "What a run records", "A sweep's parent run").
SWEEP_TAG = "vpcframe.sweep"  # parent and children: the parent's name, "paper_table1 · 12 jobs"
SWEPT_KEYS_TAG = "vpcframe.swept_keys"  # parent: "strategy,seed"
SWEEPER_PARAMS_TAG = "vpcframe.sweeper_params"  # parent: a preset's own hydra.sweeper.params
STRATEGY_TAG = "vpcframe.strategy"  # children (and vpcframe.<key> for another swept key)
SEED_TAG = "vpcframe.seed"
REUSED_TAG_PREFIX = "vpcframe.reused."  # parent: + the id of an earlier run a skipped job reused
UI_VIEW_TAG = "vpcframe.ui_view"  # parent: the saved runs-table view of the sweep
NOTE_TAG = "mlflow.note.content"  # a run's description (Markdown)
SYSTEM_PREFIX = "system/"  # tags that depend on a cache's state, not on the result
#: On a sweep's parent as ``<group>/<metric>_mean|_std|_n``.
HEADLINE_METRICS = ("test/sr_top5", "test/sr_top1", "test/nsr_top1", "test/loss",
                    "test/loc_median_m", "partition/n_classes")

#: Environment variable holding a sweep's parent run id, set by the sweep callback for its jobs
#: (inherited by launcher processes).
SWEEP_PARENT_ENV = "VPCFRAME_MLFLOW_PARENT_RUN_ID"
