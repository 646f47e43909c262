"""Appearance descriptors: batched extraction and the content-addressed feature cache.

* :func:`vpcframe.features.cache.compute_descriptors` — cached ``(N, D)`` descriptors of a session;
* :func:`vpcframe.features.extract.extract_descriptors` — the same without the cache;
* :func:`vpcframe.features.batching.iterate_batches` — uint8 image batches for inference loops.
"""
