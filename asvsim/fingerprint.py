"""The code fingerprint a trial records in its summary.json (``code_fingerprint``).

sha256 over the source of the packages a trial runs (``asvsim``, ``learning``,
``planning``: every ``*.py``) and the vessel models (``asvsim.models``: every ``*.xml``),
each file hashed under its package-relative name in sorted order, so an editable and an
installed copy of the same code agree. A resumed sweep refuses to reuse a finished trial
whose fingerprint differs from the running code's (:mod:`asvsim.sweep`).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.resources
from pathlib import Path

#: (package, file pattern) pairs the fingerprint covers.
FINGERPRINTED = (("asvsim", "*.py"), ("learning", "*.py"), ("planning", "*.py"),
                 ("asvsim.models", "*.xml"))


def source_files() -> list[tuple[str, Path]]:
    """(package-relative name, path) of every fingerprinted file, sorted by name."""
    files = []
    for package, pattern in FINGERPRINTED:
        location = Path(str(importlib.resources.files(package)))
        files += [(f"{package}/{p.name}", p) for p in location.glob(pattern)]
    return sorted(files)


@functools.lru_cache(maxsize=None)
def code_fingerprint() -> str:
    """Hex sha256 of the fingerprinted files (computed once per process)."""
    digest = hashlib.sha256()
    for name, path in source_files():
        digest.update(name.encode("utf-8") + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()
