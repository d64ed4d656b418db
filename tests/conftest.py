"""Shared pytest configuration. Slow tests carry ``@pytest.mark.slow``; CI runs them too."""

import os

# One BLAS thread, as the asvsim command runs (see asvsim/__init__.py): the
# tests' matrices are small, and threads only contend on CI's 2 cores. Set here
# too because some test modules import numpy before asvsim.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
