"""Built-in partitioning strategies (registered as entry points in ``vpcframe.strategies``).

Plugins: :mod:`~vpcframe.strategies.interval` (``time``, ``location``),
:mod:`~vpcframe.strategies.appearance_interval` (``time_appearance``, ``location_appearance``),
:mod:`~vpcframe.strategies.grid_heading`, :mod:`~vpcframe.strategies.adaptive_cells`,
:mod:`~vpcframe.strategies.appearance_graph`.

Helpers: :mod:`~vpcframe.strategies.base` (parameter checks, :class:`PartitionStrategy`),
:mod:`~vpcframe.strategies.labels` (label numbering), :mod:`~vpcframe.strategies.stats`
(``partition_stats``), :mod:`~vpcframe.strategies.cues`, :mod:`~vpcframe.strategies.merge`,
:mod:`~vpcframe.strategies.embedding`, :mod:`~vpcframe.strategies.kmeans`,
:mod:`~vpcframe.strategies.headings`, :mod:`~vpcframe.strategies.quadtree`,
:mod:`~vpcframe.strategies.small_classes`, :mod:`~vpcframe.strategies.stage_bar`,
:mod:`~vpcframe.strategies.threads`.
Nothing is imported here, so listing plugins stays cheap.
"""
