"""Thread limits for the numerical work of the appearance strategies.

OpenBLAS's worker threads busy-wait between calls. When other processes compete for the cores
(a parallel sweep, a training run, a test suite), that spinning made k-means and PCA on
descriptors 5-10x slower on a 2-core machine (see ``bench/partition.md``). Inside
:func:`single_blas_thread` BLAS runs on one thread; scikit-learn's k-means loops keep their
OpenMP threads (set ``OMP_NUM_THREADS`` to limit those).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator


@contextmanager
def single_blas_thread() -> Iterator[None]:
    """Run the enclosed code with BLAS (OpenBLAS / MKL) limited to one thread."""
    from threadpoolctl import threadpool_limits  # a dependency of scikit-learn

    with threadpool_limits(limits=1, user_api="blas"):
        yield
