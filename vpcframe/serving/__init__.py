"""The run's classifier as a model: the MLflow pyfunc model logged with every run, the test
session's per-query predictions, ``vpcframe-predict`` and the ONNX export (docs/PREDICT.md)."""
