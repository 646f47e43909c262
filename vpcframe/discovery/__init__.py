"""Iterative place discovery (docs/discovery.md).

Round 1 is the usual experiment: partition with the extractor's descriptors, fine-tune,
evaluate. Each round r >= 2 partitions again with the pooled features of round r-1's
fine-tuned backbone, fine-tunes a new classifier on the new classes and evaluates it
(DeepCluster's alternation, with place classes instead of image clusters).

- :mod:`vpcframe.discovery.descriptors`: descriptors of a checkpoint's backbone (cached).
- the rounds loop is the pipeline's (:func:`vpcframe.pipeline.run_rounds`); what each round
  records is the recorder's (:class:`vpcframe.tracking.recorder.RunRecorder`); the check of
  ``discovery.rounds`` against the strategy is the run object's
  (:func:`vpcframe.config.run.check_rounds`).
"""
