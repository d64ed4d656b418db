"""Identify the controllers' 3-DOF model of a boat: ``python scripts/identify.py [--model asv|otter|FILE] [--out F]``.

The same as ``asvsim identify`` (asvsim.platforms.identification): training manoeuvres on the
6-DOF boat, bounded least squares per equation with 95 % intervals and residuals, a held-out
zig-zag check, and a controller TOML with the identified ``[model]`` table.
"""

from __future__ import annotations

import sys

from asvsim.cli import main

if __name__ == "__main__":
    sys.exit(main(["identify", *sys.argv[1:]]))
