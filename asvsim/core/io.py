"""Atomic result files: write to a temporary file beside the target, then rename.

An interrupted run therefore never leaves a half-written file that looks whole. Output paths
are checked up front (:func:`check_out_dir`, :func:`check_out_file`), once, by every command
that writes, so a wrong ``--out`` fails before any work with one message naming the path.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from asvsim.errors import OutputError

# mkstemp creates files readable by the owner only; result files should get the
# usual permissions (0666 minus the process umask), as open() would give them.
_UMASK = os.umask(0)
os.umask(_UMASK)
_FILE_MODE = 0o666 & ~_UMASK


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (same-directory temp file + os.replace)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, _FILE_MODE)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_safe(obj: Any) -> Any:
    """``obj`` with every non-finite float (NaN, +-inf) replaced by None, numpy scalars and
    arrays turned into Python numbers and lists, tuples into lists: what strict JSON can hold."""
    if isinstance(obj, dict):
        return {key: json_safe(value) for key, value in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [json_safe(value) for value in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def atomic_write_json(path: str | Path, obj: Any) -> Path:
    """Write ``obj`` as indented, strict JSON (keys sorted, so equal inputs give equal bytes):
    undefined numbers (NaN, infinities) are written as null (:func:`json_safe`), never as the
    ``NaN`` / ``Infinity`` that other JSON readers refuse."""
    text = json.dumps(json_safe(obj), indent=2, sort_keys=True, allow_nan=False)
    return atomic_write_text(path, text + "\n")


def atomic_write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[Any]]) -> Path:
    """Write a CSV with ``header`` and ``rows`` atomically; floats use repr (round-trip exact)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])
    return atomic_write_text(path, buf.getvalue())


def atomic_write_npz(path: str | Path, **arrays: Any) -> Path:
    """Write arrays as an uncompressed ``.npz`` atomically."""
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return atomic_write_bytes(path, buf.getvalue())


def atomic_write_png(path: str | Path, fig: Any, dpi: int, **savefig_kwargs: Any) -> Path:
    """Render a matplotlib figure to PNG in memory and write it atomically.

    The "Software" metadata (matplotlib's version) is left out, so the same
    figure gives the same bytes on any installation.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None}, **savefig_kwargs)
    return atomic_write_bytes(path, buf.getvalue())


def _file_above(path: Path) -> Path | None:
    """The nearest existing ancestor of ``path`` if it is not a directory (None: the ancestors
    that exist are directories, so the missing ones can be made)."""
    for parent in path.absolute().parents:
        if parent.exists():
            return None if parent.is_dir() else parent
    return None


def check_out_dir(path: str | Path) -> Path:
    """``path`` as an output folder to be made: it must be absent or an empty directory, and
    not under a file. OutputError (FileExistsError when it holds files) naming the path and what
    is wrong, checked before any work so that nothing is written into the wrong place."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{path}: is a file, not a directory (choose another --out)")
    if path.is_dir() and any(path.iterdir()):
        raise FileExistsError(f"{path}: output directory exists and is not empty "
                              "(choose another --out or remove it)")
    above = _file_above(path)
    if above is not None:
        raise OutputError(f"{path}: cannot create the output directory ({above} is a file)")
    return path


def check_out_file(path: str | Path) -> Path:
    """``path`` as an output file to be (over)written: not a directory, and not under a file.
    OutputError naming the path and what is wrong."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"{path}: is a directory, not a file (choose another --out)")
    above = _file_above(path)
    if above is not None:
        raise OutputError(f"{path}: cannot create the output file ({above} is a file)")
    return path


def read_npz(path: str | Path, names: Sequence[str], error: type[Exception]) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` file ``path`` (no pickles); ``error`` (e.g. RunFolderError)
    naming the file when it is missing, not an npz archive, unreadable or lacks one of ``names``."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{path}: not found")
    if not zipfile.is_zipfile(path):  # np.load would call any other file "pickled data"
        raise error(f"{path}: not a readable .npz file (not a zip archive as numpy.savez writes)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise error(f"{path}: not a readable .npz file ({exc})") from None
    missing = [k for k in names if k not in arrays]
    if missing:
        raise error(f"{path}: missing array {missing[0]!r} (need {', '.join(names)}; have {', '.join(sorted(arrays))})")
    return arrays
