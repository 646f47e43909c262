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
