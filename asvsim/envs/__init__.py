"""Gymnasium environments over the mission and the boat (needs the ``gym`` extra).

Importing this package registers them (Gymnasium 1.x loads no plugins by entry point)::

    import gymnasium
    env = gymnasium.make("asvsim.envs:asvsim/Survey-v0")           # imports asvsim.envs first
    env = gymnasium.make("asvsim.envs:asvsim/Helm-v0")

* ``asvsim/Survey-v0`` (:mod:`asvsim.envs.survey`): choose the next sampling waypoint of the
  bathymetry survey; keywords ``config`` (a TrialConfig, or its keys as keywords), ``action``
  ("discrete" water cells or a "box" point), ``reward`` ("nmse" or "variance"), ``plan_length``,
  ``random_start``, ``render_mode``.
* ``asvsim/Helm-v0`` (:mod:`asvsim.envs.helm`): the thrusters at the control rate along a course;
  keywords ``config`` (a HelmConfig, or its keys), ``render_mode``.

Reference policies: :mod:`asvsim.envs.policies`. ``import asvsim`` never imports this package.
"""

from __future__ import annotations

try:
    import gymnasium
except ImportError as exc:  # the one place the extra is needed
    raise ImportError("asvsim.envs needs gymnasium: pip install 'asvsim[gym]'") from exc

#: Registered environment ids -> entry points.
ENV_IDS = {
    "asvsim/Survey-v0": "asvsim.envs.survey:SurveyEnv",
    "asvsim/Helm-v0": "asvsim.envs.helm:HelmEnv",
}

for _id, _entry in ENV_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry)
del _id, _entry
