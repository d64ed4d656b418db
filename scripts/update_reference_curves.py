"""Regenerate the reference error curves of the regression tests and report what changed.

    python scripts/update_reference_curves.py                # all sets, store them
    python scripts/update_reference_curves.py --dry-run      # only report the changes
    python scripts/update_reference_curves.py --set kinematic-lake --workers 2
    python scripts/update_reference_curves.py --calibrate    # is the band still right?

For each reference set (``asvsim.experiments.reference.REFERENCE_SETS``) this runs its trials,
prints per planner and sample window the old and new geometric mean (flagging changes
outside the band the tests use), and writes ``tests/reference/<set>.json``. Commit the
new files together with the change that moved the curves, and say why in the message.
``--calibrate`` instead measures how far harmless perturbations and deliberately weakened
learners move the curves, and whether the band tolerates or catches each (writes nothing).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from asvsim.experiments.executors import LocalExecutor, default_workers
from asvsim.experiments.reference import (REFERENCE_SETS, calibrate, diff_report, load_reference,
                                    measure, save_reference)

REFERENCE_DIR = Path(__file__).resolve().parent.parent / "tests" / "reference"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", action="append", choices=sorted(REFERENCE_SETS),
                        help="reference set(s) to regenerate (default: all)")
    parser.add_argument("--workers", type=int, default=default_workers())
    parser.add_argument("--dry-run", action="store_true", help="report, do not write")
    parser.add_argument("--calibrate", action="store_true",
                        help="measure the band's margins instead (writes nothing)")
    args = parser.parse_args(argv)
    for name in args.set or sorted(REFERENCE_SETS):
        if args.calibrate:
            with tempfile.TemporaryDirectory(prefix=f"cal_{name}_") as tmp:
                for line in calibrate(REFERENCE_SETS[name], tmp, LocalExecutor(args.workers)):
                    print(f"{name}: {line}")
            continue
        path = REFERENCE_DIR / f"{name}.json"
        with tempfile.TemporaryDirectory(prefix=f"ref_{name}_") as tmp:
            new = measure(REFERENCE_SETS[name], tmp, LocalExecutor(args.workers))
        for line in diff_report(load_reference(path), new):
            print(line)
        if not args.dry_run:
            save_reference(path, new)
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
