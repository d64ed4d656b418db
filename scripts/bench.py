"""Benchmarks: ``python scripts/bench.py NAME [options]`` prints one JSON object.

Each benchmark lives in ``scripts/bench_NAME.py`` (hyphens in NAME become underscores) and defines
``run(argv: list[str]) -> dict``; this file only dispatches and prints, so that
every figure is measured by a script, never by a timed test.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path

# Every benchmark measures the single-threaded design (small matrices; sweeps run
# one trial per core): pin BLAS to one thread before numpy is imported, as the
# asvsim command does. A value the user exported wins, and is reported.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

HERE = Path(__file__).resolve().parent


def available() -> list[str]:
    """Benchmark names; ``bench_closed_loop.py`` is called ``closed-loop``."""
    return sorted(p.stem.removeprefix("bench_").replace("_", "-") for p in HERE.glob("bench_*.py"))


def main(argv: list[str]) -> int:
    names = available()
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: python scripts/bench.py {{{','.join(names)}}} [options]")
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in names:
        print(f"unknown benchmark {name!r}; available: {', '.join(names)}", file=sys.stderr)
        return 2
    sys.path.insert(0, str(HERE))
    module = importlib.import_module("bench_" + name.replace("-", "_"))
    result = module.run(rest)
    print(json.dumps(result, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
