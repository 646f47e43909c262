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

# Comparing runs in the MLflow UI (issue #21; docs/TRACKING.md "Compare in the UI").
#: Parent and children: the sweep's short title (``paper_table1 · 12 jobs``), the parent's name.
SWEEP_TAG = "vpcframe.sweep"
#: Parent: the keys the sweep varies, comma-separated (``strategy,seed``).
SWEPT_KEYS_TAG = "vpcframe.swept_keys"
#: Parent: the sweeper's own ``hydra.sweeper.params`` (an experiment's sweep), ``key=values ...``.
SWEEPER_PARAMS_TAG = "vpcframe.sweeper_params"
#: Children: the strategy's entry-point name and the seed; another swept key ``k``: ``vpcframe.k``.
STRATEGY_TAG = "vpcframe.strategy"
SEED_TAG = "vpcframe.seed"
#: Parent: ``vpcframe.reused.<run id>`` names an earlier FINISHED run that a skipped job reused.
REUSED_TAG_PREFIX = "vpcframe.reused."
#: MLflow's run description (Markdown), shown on the run's page.
NOTE_TAG = "mlflow.note.content"
#: Prefix of values that depend on a cache's state, not on the result (tags, ignored by reports).
SYSTEM_PREFIX = "system/"
#: The headline metrics: on a sweep's parent as ``<group>/<metric>_mean|_std|_n``.
HEADLINE_METRICS = ("test/sr_top5", "test/sr_top1", "test/nsr_top1", "test/loss",
                    "test/loc_median_m", "partition/n_classes")
#: Parent: the UI's saved view of the sweep's runs grouped by strategy (``#/experiments/...``).
UI_VIEW_TAG = "vpcframe.ui_view"
