"""Metric plugins (entry-point group ``vpcframe.metrics``) and the helpers they share.

Plugins: ``sr`` (:mod:`.success_rate`), ``nsr`` (:mod:`.success_rate`), ``loss``
(:mod:`.loss`), ``counts`` (:mod:`.counts`), ``localization`` (:mod:`.localization`); the
per-class table is :func:`vpcframe.metrics.per_class.per_class_table`. Definitions and
conventions (valid images only, tie rule, clamping of top-X) are in ``docs/evaluation.md``.
"""
