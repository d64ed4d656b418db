"""The code fingerprint a trial records in its summary.json (``code_fingerprint``).

sha256 over the source of the packages a trial runs (``asvsim``, ``learning``,
``planning``: every ``*.py`` in the whole package tree, subpackages included) and the vessel
models (every ``*.xml``, in ``asvsim/models/``), each file hashed under its package-relative path
(``asvsim/core/config.py``, ``asvsim/experiments/config.py``: two modules of one name never
collide) in sorted order, so an editable and an installed copy of the same code agree. A resumed sweep refuses to reuse a finished trial
whose fingerprint differs from the running code's (:mod:`asvsim.experiments.sweep`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.resources
from pathlib import Path

#: (package, file pattern) pairs the fingerprint covers; patterns match at any depth.
FINGERPRINTED = (("asvsim", "*.py"), ("asvsim", "*.xml"), ("learning", "*.py"),
                 ("planning", "*.py"))


def source_files() -> list[tuple[str, Path]]:
    """(package-relative name, path) of every fingerprinted file, sorted by name."""
    files = []
    for package, pattern in FINGERPRINTED:
        location = Path(str(importlib.resources.files(package)))
        files += [(f"{package}/{p.relative_to(location).as_posix()}", p)
                  for p in location.rglob(pattern) if "__pycache__" not in p.parts]
    return sorted(files)


@functools.lru_cache(maxsize=None)
def code_fingerprint() -> str:
    """Hex sha256 of the fingerprinted files (computed once per process)."""
    digest = hashlib.sha256()
    for name, path in source_files():
        digest.update(name.encode("utf-8") + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()
