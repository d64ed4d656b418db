"""learning and planning limit BLAS to one thread at import, in a fresh process each."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from learning._threads import THREAD_VARIABLES

# Prints the thread counts of the loaded BLAS libraries after numpy alone, then after IMPORT.
PROBE = """
import json
import numpy, scipy.linalg
from threadpoolctl import threadpool_info

def blas():
    return sorted(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")

before = blas()
{imports}
from learning._threads import limit_blas_threads
print(json.dumps({{"before": before, "after": blas(), "how": limit_blas_threads()}}))
"""


def _probe(imports: str, exported: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    if exported is not None:
        env.update(dict.fromkeys(THREAD_VARIABLES, exported))
    code = PROBE.format(imports=imports)
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


needs_cores = pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="BLAS is single-threaded on one core anyway")


@needs_cores
@pytest.mark.parametrize("package", ["learning", "planning"])
def test_importing_the_package_alone_limits_already_loaded_blas_to_one_thread(package):
    # numpy and scipy come first, as in a user's script: the environment is too late for them
    got = _probe(f"import {package}", exported=None)
    assert max(got["before"]) > 1, "control: without the limit BLAS runs threaded"
    assert got["after"] == [1] * len(got["before"])
    assert got["how"] == "limited"


def test_an_exported_thread_count_wins_and_asvsim_needs_no_threadpoolctl():
    # import asvsim exports 1 before numpy; a user's own value is kept by learning too
    got = _probe("import asvsim, learning, planning", exported="2")
    assert got["before"] == got["after"] == [2] * len(got["before"])
    assert got["how"] == "user"
    code = "import sys, asvsim, learning; print('threadpoolctl' in sys.modules)"
    probe = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    assert probe.stdout.strip() == "False"
