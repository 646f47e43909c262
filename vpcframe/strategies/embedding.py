"""Appearance descriptors made ready for clustering: optional PCA, optional L2 normalisation.

Memory matters here (NCLT-scale input is 25k × 4096 float32 = 400 MB): nothing is promoted to
float64, PCA is fitted on a seeded subsample of at most :data:`PCA_FIT_ROWS` rows and applied
in row chunks, and normalisation copies the matrix at most once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: PCA is fitted on at most this many rows (a seeded random subsample), then applied to all.
PCA_FIT_ROWS = 8192
#: Rows per chunk when projecting or normalising.
CHUNK_ROWS = 4096


@dataclass(frozen=True)
class Embedded:
    """Features ready for clustering.

    Attributes:
        values: ``(N, d)`` float32.
        owned: True if ``values`` is a new array (safe to modify in place), False if it is the
            caller's array itself.
    """

    values: np.ndarray
    owned: bool


def embed(
    features: np.ndarray, pca_dim: int | None, normalize: bool, seed: int
) -> Embedded:
    """Reduce and/or normalise ``(N, D)`` float features.

    Args:
        features: ``(N, D)`` floating array (float32 avoids any full-size copy).
        pca_dim: number of principal components kept, or ``None`` for no PCA. Capped at
            ``min(N, D)``; centred projection (whitening off).
        normalize: scale every row to unit L2 norm (after PCA); all-zero rows stay zero.
        seed: seeds the PCA subsample and randomized SVD.

    Returns:
        :class:`Embedded` with ``(N, d)`` float32 values, ``d = min(pca_dim, N, D)`` or ``D``.
    """
    x = np.asarray(features)
    owned = False
    if x.dtype != np.float32:
        x = x.astype(np.float32)
        owned = True
    if pca_dim is not None:
        x, owned = _pca(x, pca_dim, seed), True
    if normalize:
        if not owned:
            x, owned = x.copy(), True
        for start in range(0, len(x), CHUNK_ROWS):
            block = x[start : start + CHUNK_ROWS]
            norms = np.linalg.norm(block, axis=1, keepdims=True)
            np.divide(block, norms, out=block, where=norms > 0)
    return Embedded(x, owned)


def _pca(x: np.ndarray, pca_dim: int, seed: int) -> np.ndarray:
    from sklearn.decomposition import PCA

    n, d = x.shape
    n_components = min(pca_dim, n, d)
    rng = np.random.default_rng(seed)
    if n > PCA_FIT_ROWS:
        rows = np.sort(rng.choice(n, size=PCA_FIT_ROWS, replace=False))
        sample = x[rows]
    else:
        sample = x
    n_components = min(n_components, len(sample))
    pca = PCA(n_components=n_components, svd_solver="auto", random_state=seed)
    pca.fit(sample)
    mean = pca.mean_.astype(np.float32)
    components = pca.components_.astype(np.float32)
    out = np.empty((n, n_components), dtype=np.float32)
    for start in range(0, n, CHUNK_ROWS):
        block = x[start : start + CHUNK_ROWS]
        np.matmul(block - mean, components.T, out=out[start : start + CHUNK_ROWS])
    return out
