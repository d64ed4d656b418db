"""Sweep configuration: product expansion, stable folder names, and bad input named by key."""

import pytest

from asvsim.errors import ConfigError
from asvsim.core.config import dumps_toml, load_toml, to_mapping
from asvsim.experiments.config import SweepConfig, expand, trial_id
from tests.experiments.test_sweep_run import FakeTrialConfig


def test_expand_is_the_full_product_with_overrides():
    sweep = SweepConfig(worlds=("lake", "lake:3"), planners=("informative", "random"),
                        platforms=("kinematic",), rho0=(0.2, 0.6, 1.0), seeds=(0, 7),
                        trial={"samples": 50, "capacity": 20})
    specs = expand(sweep, FakeTrialConfig)
    assert len(specs) == sweep.n_trials == 2 * 2 * 1 * 3 * 2
    combos = {(s.world, s.planner, s.platform, s.rho0, s.seed) for s in specs}
    assert len(combos) == len(specs)
    for s in specs:
        assert (s.config.world, s.config.planner, s.config.rho0, s.config.seed) == \
            (s.world, s.planner, s.rho0, s.seed)
        assert s.config.samples == 50 and s.config.capacity == 20
    assert len({s.trial_id for s in specs}) == len(specs)


def test_folder_names_are_stable_and_filesystem_safe():
    a = SweepConfig(planners=("random", "informative"), seeds=(2, 1))
    b = SweepConfig(planners=("informative", "random"), seeds=(1, 2))
    assert {s.trial_id for s in expand(a, FakeTrialConfig)} == \
        {s.trial_id for s in expand(b, FakeTrialConfig)}
    assert trial_id("lake:3", "random", "kinematic", 0.6, 4) == \
        "lake-3__random__kinematic__rho0.6__seed4"
    name = trial_id("/data/my lake/survey.npz", "random", "kinematic", 0.6, 0)
    assert "/" not in name and " " not in name and name.startswith("survey-")
    # Two files with the same stem in different folders still get different names.
    assert name != trial_id("/other/survey.npz", "random", "kinematic", 0.6, 0)


@pytest.mark.parametrize("kwargs, key", [
    ({"seeds": ()}, "seeds"),
    ({"planners": ()}, "planners"),
    ({"worlds": ()}, "worlds"),
    ({"seeds": (1, 1)}, "seeds"),
    ({"trial": {"seed": 3}}, "trial.seed"),
    ({"trial": {"planner": "random"}}, "trial.planner"),
])
def test_empty_duplicate_or_swept_axes_are_errors(kwargs, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        SweepConfig(**kwargs)


def test_unknown_or_invalid_trial_keys_fail_at_expansion_naming_the_key():
    with pytest.raises(ConfigError, match=r"trial\.capacty"):
        expand(SweepConfig(trial={"capacty": 5}), FakeTrialConfig)
    with pytest.raises(ConfigError, match=r"^planners: 'greedy'"):  # the sweep file's own key
        expand(SweepConfig(planners=("informative", "greedy")), FakeTrialConfig)
    with pytest.raises(ConfigError, match=r"trial\.capacity"):
        expand(SweepConfig(trial={"capacity": 0}), FakeTrialConfig)


def test_toml_roundtrip_and_unknown_top_level_key(tmp_path):
    sweep = SweepConfig(worlds=("lake",), planners=("random",), rho0=(0.1, 0.5),
                        seeds=(0, 1, 2), trial={"samples": 30})
    path = tmp_path / "s.toml"
    path.write_text(dumps_toml(to_mapping(sweep)))
    assert load_toml(SweepConfig, path) == sweep
    path.write_text('planers = ["random"]\n')
    with pytest.raises(ConfigError, match=r"s\.toml.*unknown key planers"):
        load_toml(SweepConfig, path)
    path.write_text("rho0 = [0.5, 1.5]\n")
    with pytest.raises(ConfigError, match=r"rho0.*1\.5"):
        load_toml(SweepConfig, path)
