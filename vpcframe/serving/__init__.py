"""A run's classifier as a model: pyfunc model, predictions, ``vpcframe-predict`` (docs/PREDICT.md)."""
