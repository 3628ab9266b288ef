"""Contracts of the Hydra internals the command shell relies on (uavrl/configuration/hydra_adapter.py): each test
states one behaviour of Hydra's own that a sweep's validation assumes, checked against Hydra's public
composition where one gives the same answer, so a Hydra upgrade that changes it fails here first."""

from __future__ import annotations

import pytest
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.override_parser.types import ValueType
from omegaconf import OmegaConf

from uavrl.configuration.config import compose, config_dir
from uavrl.configuration.hydra_adapter import apply_overrides, config_loader, overrides_dirname, split_sweep


def parse(*overrides: str, loader=None) -> list:
    return OverridesParser.create(config_loader=loader).parse_overrides(list(overrides))


def test_overrides_applied_to_a_composed_config_are_hydras_composition_of_them():
    """One composition, a job's value overrides applied over it: the config Hydra composes with them
    (a sweep varies values over one composition; a swept config group is composed per job)."""
    job = ["seed=3", "budget=17", "coverage.grid_n=31"]
    cfg = compose("optimize", [])
    apply_overrides(parse(*job), cfg)
    want = compose("optimize", job)
    assert OmegaConf.to_container(cfg) == OmegaConf.to_container(want)
    plain = OmegaConf.create({"a": 1, "b": {"c": 2}, "d": 3})  # Hydra's grammar: set, add, force-add, delete
    apply_overrides(parse("a=5", "+e=x", "++b.c=9", "~d"), plain)
    assert OmegaConf.to_container(plain) == {"a": 5, "b": {"c": 9}, "e": "x"}


def test_the_override_dirname_is_the_one_hydra_composes():
    job = ["seed=3", "budget=10", "problem=P4"]
    cfg = compose("optimize", job, return_hydra_config=True)
    conf = cfg.hydra.job.config.override_dirname
    got = overrides_dirname(parse(*job), conf.kv_sep, conf.item_sep, list(conf.exclude_keys))
    assert got == cfg.hydra.job.override_dirname == "budget=10,problem=P4,seed=3"  # sorted, Hydra's separators
    assert overrides_dirname(parse(*job), "-", "/", ["seed"]) == "budget-10/problem-P4"


def test_the_loader_lists_a_config_groups_options_for_a_glob():
    (o,) = parse("curve=glob(*)", loader=config_loader(str(config_dir())))
    assert o.value_type == ValueType.GLOB_CHOICE_SWEEP
    options = set(o.sweep_string_iterator())
    assert {"spiral", "oval", "fourier", "formation"} <= options


@pytest.mark.parametrize(
    "overrides,jobs",
    [
        (
            ["seed=1,2", "budget=5,6"],
            [["seed=1", "budget=5"], ["seed=1", "budget=6"], ["seed=2", "budget=5"], ["seed=2", "budget=6"]],
        ),
        (
            ["seed=range(3)", "problem=P4"],
            [["seed=0", "problem=P4"], ["seed=1", "problem=P4"], ["seed=2", "problem=P4"]],
        ),
        (["seed=7"], [["seed=7"]]),
    ],
)
def test_the_basic_sweepers_jobs_are_the_cartesian_product_last_fastest(overrides, jobs):
    assert split_sweep(parse(*overrides)) == jobs
