"""``vpcframe-report``: tables and plots of finished runs read from MLflow.

:mod:`.runs` selects the runs, :mod:`.columns` says what is shown and how it is written,
:mod:`.table` builds per-run and grouped tables, :mod:`.markdown` and :mod:`.plots` write them,
:mod:`.build` puts it together (:func:`vpcframe.report.build.build_report`).
"""
