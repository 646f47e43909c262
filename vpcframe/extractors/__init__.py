"""Feature extractors (plugins of the ``vpcframe.extractors`` entry-point group).

Each gives appearance descriptors (``build_descriptor_model``) and a backbone to fine-tune
(``build_backbone``); see ``docs/extractors.md``. Modules are imported lazily by the registry,
so importing this package is cheap.
"""
