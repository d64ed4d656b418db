"""The controllers' 3-DOF model a boat gets by default: the identified model shipped for asv and otter.

``ModelConfig.source = "boat"`` (the default) means "this boat's default model". For the shipped
boats ``asv`` and ``otter`` that is the identified model of ``asvsim/models/<boat>_identified.toml``
(written by ``asvsim identify --model <boat> --out asvsim/models/<boat>_identified.toml``; the
tests check that regenerating it reproduces it); for a user's own MJCF file it is the physical
model derived from the file (``source = "physics"``), because no identified model of that boat
exists until its user runs ``asvsim identify --model FILE --out F`` and gives F's ``[model]``.
A resolved ``ModelConfig`` (source "physics" or "identified" with its values) is what a trial's
config.toml records; a shipped model carries its boat's name (``ModelConfig.boat``), so a
config whose boat is changed afterwards (``dataclasses.replace``, an edited config.toml) is
resolved again for the new boat instead of keeping the old boat's values.
"""

from __future__ import annotations

import functools
from dataclasses import replace
from importlib import resources

from asvsim.control.config import ControllerConfig, ModelConfig
from asvsim.control.model import ManeuveringModel
from asvsim.core.config import load_toml

#: Boats with a shipped identified model: VesselConfig.model name -> file in asvsim/models.
SHIPPED = {"asv": "asv_identified.toml", "otter": "otter_identified.toml"}


@functools.lru_cache(maxsize=None)
def shipped_model(boat: str) -> ModelConfig | None:
    """The identified ``[model]`` shipped for the boat named ``boat``, or None for any other boat."""
    name = SHIPPED.get(boat)
    if name is None:
        return None
    with resources.as_file(resources.files("asvsim.models") / name) as path:
        return replace(load_toml(ControllerConfig, path).model, boat=boat)


def resolve(config: ModelConfig, boat: str) -> ModelConfig:
    """``config`` with source "boat", or another boat's shipped model, replaced by the default of
    ``boat`` (module doc); "physics" and a user's identified model unchanged."""
    if config.source == "physics" or (config.source == "identified" and config.boat in ("", boat)):
        return config
    shipped = shipped_model(boat)
    return ModelConfig(source="physics") if shipped is None else shipped


def controller_model(config: ModelConfig, boat: str, params) -> ManeuveringModel:
    """The ``ManeuveringModel`` the controllers of boat ``boat`` (``VesselConfig.model``) with
    parameters ``params`` (``sim.params``) use under ``config``."""
    return ManeuveringModel.from_config(resolve(config, boat), params)
