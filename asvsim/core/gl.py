"""Choosing MuJoCo's OpenGL backend for offscreen rendering, before ``mujoco`` is first imported.

MuJoCo's Python bindings read ``MUJOCO_GL`` once, when ``mujoco`` is imported, so the choice
must come first. A value the user exported wins; otherwise EGL (Mesa's, headless) when its
library is present, else OSMesa (software).
"""

from __future__ import annotations

import ctypes.util
import os
import sys

from asvsim.errors import RenderError

#: (MUJOCO_GL value, the shared library it needs), in order of preference.
BACKENDS = (("egl", "EGL"), ("osmesa", "OSMesa"))
INSTALL_HINT = ("install Mesa's EGL (Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri) "
                "or OSMesa (apt-get install libosmesa6), or set MUJOCO_GL")


def choose_gl_backend(environ=os.environ, modules=sys.modules, find_library=ctypes.util.find_library) -> str:
    """Set ``environ["MUJOCO_GL"]`` for offscreen rendering and return it.

    Raises RenderError when no backend library is found, or when ``mujoco`` was imported
    already without MUJOCO_GL (its choice is then made and cannot change).
    """
    chosen = environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        return chosen
    if "mujoco" in modules:
        raise RenderError("offscreen rendering: mujoco was imported before the GL backend was chosen; "
                          "set MUJOCO_GL=egl (or osmesa) in the environment")
    for name, library in BACKENDS:
        if find_library(library):
            environ["MUJOCO_GL"] = name
            return name
    raise RenderError(f"offscreen rendering needs an OpenGL backend and none was found: {INSTALL_HINT}")
