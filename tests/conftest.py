"""Shared pytest configuration. Slow tests carry ``@pytest.mark.slow``; CI runs them too."""

import atexit
import os
import shutil
import tempfile

# One BLAS thread, as the asvsim command runs (see asvsim/__init__.py): the
# tests' matrices are small, and threads only contend on CI's 2 cores. Set here
# too because some test modules import numpy before asvsim.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

# The hydrostatics tables kept between processes (asvsim.physics.hydrostatics.table_cache_dir)
# go to a folder of this session, shared with the trials it starts in subprocesses, not to the
# user's cache. A folder the user chose is kept.
if "ASVSIM_CACHE_DIR" not in os.environ:
    os.environ["ASVSIM_CACHE_DIR"] = tempfile.mkdtemp(prefix="asvsim-test-cache-")
    atexit.register(shutil.rmtree, os.environ["ASVSIM_CACHE_DIR"], ignore_errors=True)

# MuJoCo reads MUJOCO_GL once, at its first import: choose the offscreen backend now, so that
# tests/mission/test_record.py can render in this process. No backend found: that test fails
# with the message naming what to install (the choice is only made here, nothing rendered).
if "MUJOCO_GL" not in os.environ:
    from asvsim.core.gl import choose_gl_backend
    from asvsim.errors import RenderError

    try:
        choose_gl_backend()
    except RenderError:
        pass
