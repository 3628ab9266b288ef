"""The typed config tree: every YAML option of every schema-typed group under conf/, composed in its
primary config, against the schema it names and the settings class it configures.

For each option: (a) its keys are exactly the schema's fields (nested sections too: curve.box);
(b) where the settings class carries defaults (Scenario, CoverageSpec, EnergySpec, EnvSettings,
TrainSettings, TD3Config, Limits, ScanSettings, the curves' Param defaults and boxes), the YAML's
values equal them; (c) an unknown key, a value of the wrong type and a deletion are refused at
compose time by a ConfigError naming the key. Also: ``sweep_jobs`` expands ``-m`` overrides the way
Hydra's basic sweeper does (Cartesian product, the last override varying fastest).
"""

from __future__ import annotations

import dataclasses
import typing
from functools import cache
from typing import Any

import pytest
from omegaconf import OmegaConf

from uavrl.configuration.config import compose, config_dir, sweep_jobs
from uavrl.core.errors import ConfigError
from uavrl.configuration.schema import GROUPS, curve_schema, roots, schema_of
from uavrl.core.settings import Settings

CONF = config_dir()


def primary(group: str) -> str:
    """A primary config (uavrl.configuration.schema.roots()) that composes ``group``: the one with the fewest groups
    (a compose costs ~0.1 s per config group), the first of those listed."""
    found = [
        (len(groups), i, name)
        for i, (name, (_, groups)) in enumerate(roots().items())
        if group in groups and (CONF / f"{name}.yaml").is_file()
    ]
    return min(found)[2]


def group_options() -> list[tuple[str, str]]:
    """(group, option) for every YAML of every group that has a schema provider; groups without a
    YAML yet are skipped."""
    out = []
    for group in GROUPS:
        if any(group in groups for _, groups in roots().values()):
            out += [(group, p.stem) for p in sorted((CONF / group).glob("*.yaml"))]
    return out


OPTIONS = group_options()


BRIEF = (
    "scenario",
    "curve",
    "energy",
    "coverage",
    "env",
    "problem",
    "agent",
    "logger",
    "train",
    "limits",
    "scan",
    "optimizer",
)


def test_the_groups_of_the_brief_have_options():
    assert set(BRIEF) <= {g for g, _ in OPTIONS}


@cache
def package(group: str, option: str) -> str:
    """Where the option's own keys sit in the composed config: its ``# @package`` header's path
    (``logger.csv``: a group of which several options may be selected at once), else the group."""
    first = (CONF / group / f"{option}.yaml").read_text().lstrip().splitlines()[0]
    header = first.removeprefix("# @package").strip() if first.startswith("# @package") else ""
    return header if header and header != "_global_" else group


@cache
def option_yaml(group: str, option: str) -> tuple[dict[str, Any], str]:
    """The option's own keys (``defaults`` dropped; a ``_global_`` package unwrapped) and the name
    of the schema its defaults list starts from."""
    path = CONF / group / f"{option}.yaml"
    raw = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    defaults = raw.pop("defaults")
    entry = next(d for d in defaults if isinstance(d, str) and d.split("@")[0].endswith("_schema"))
    schema_name = entry.split("@")[0].rsplit("/", 1)[-1][: -len("_schema")]
    if path.read_text().lstrip().startswith("# @package _global_"):
        raw = raw[group]
    return raw, schema_name


def schema_for(group: str, option: str) -> type:
    _, name = option_yaml(group, option)
    provided = GROUPS[group]()
    assert name in provided, f"conf/{group}/{option}.yaml names {name}_schema, which {group} does not provide"
    return provided[name]


def nested(schema: type, name: str) -> type | None:
    """The schema of a nested section (a dataclass field), else None."""
    hint = typing.get_type_hints(schema)[name]
    return hint if dataclasses.is_dataclass(hint) else None


def key_mismatch(values: dict[str, Any], schema: type, path: str) -> list[str]:
    names = {f.name for f in dataclasses.fields(schema)}
    bad = [f"{path}{k} (not in the schema)" for k in sorted(set(values) - names)]
    bad += [f"{path}{k} (missing from the YAML)" for k in sorted(names - set(values))]
    for k in sorted(names & set(values)):
        sub = nested(schema, k)
        if sub is not None:
            bad += key_mismatch(values[k], sub, f"{path}{k}.")
    return bad


@cache
def composed(group: str, option: str) -> tuple[type, dict[str, Any]]:
    """The type and the values of the group's node, the option composed in its primary config."""
    cfg = compose(primary(group), [f"{group}={option}"])
    node = OmegaConf.select(cfg, package(group, option))
    return OmegaConf.get_type(node), OmegaConf.to_container(node, resolve=True)


def same(a: Any, b: Any) -> bool:
    """Equal as config values: tuples and lists alike, ints equal to floats of the same value."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    return a == b


# ---- (a) keys ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("group,option", OPTIONS)
def test_yaml_keys_equal_the_schema_fields(group, option):
    values, _ = option_yaml(group, option)
    schema = schema_for(group, option)
    assert key_mismatch(values, schema, f"{group}.") == []
    # composed in its primary config, the group is typed by exactly that schema and holds the YAML's values
    schema_type, got = composed(group, option)
    assert schema_type is schema
    assert got.keys() == values.keys()
    for k, v in values.items():
        if not (isinstance(v, str) and "${" in v):  # interpolations are resolved on compose
            assert same(got[k], v), (k, got[k], v)


# ---- (b) the settings classes' defaults ----------------------------------------------------------
def settings_class(schema: type) -> type:
    """The settings class whose derived schema is ``schema`` (schema_of is cached: identity)."""
    todo, seen = [Settings], set()
    while todo:
        cls = todo.pop()
        for sub in cls.__subclasses__():
            if sub not in seen:
                seen.add(sub)
                todo.append(sub)
                if schema_of(sub) is schema:
                    return sub
    raise LookupError(schema)


WITH_DEFAULTS = [
    ("scenario", "paper"),
    ("coverage", "default"),
    ("energy", "default"),
    ("env", "default"),
    ("train", "default"),
    ("agent", "td3"),
    ("limits", "default"),
    ("scan", "default"),
]


@pytest.mark.parametrize("group,option", WITH_DEFAULTS)
def test_yaml_values_equal_the_settings_defaults(group, option):
    cls = settings_class(schema_for(group, option))
    defaults = cls()  # every field has a default: the Python API's defaults
    _, got = composed(group, option)
    diff = {
        f.name: (got[f.name], getattr(defaults, f.name))
        for f in dataclasses.fields(cls)
        if not same(got[f.name], getattr(defaults, f.name))
    }
    assert diff == {}, f"conf/{group}/{option}.yaml differs from {cls.__name__}()"


def curve_options() -> list[str]:
    return [o for g, o in OPTIONS if g == "curve"]


@pytest.mark.parametrize("option", curve_options())
def test_curve_yaml_equals_the_family_declaration(option):
    from uavrl.physics import CURVES

    cls = CURVES[option]
    assert schema_for("curve", option) is curve_schema(cls)
    _, got = composed("curve", option)
    assert got["name"] == cls.name
    for p in cls.params:
        assert same(got[p.name], p.default), p.name
        assert same(got["box"][p.name], list(p.box)), p.name
    for key, allowed in cls.options.items():
        assert got[key] == allowed[0], key  # the first allowed value is the default convention


# ---- (c) refused at compose time ---------------------------------------------------------------------
def wrong_value(value: Any) -> str:
    """An override of the wrong type for a key whose YAML value is ``value``: a list for a string,
    a word for a number, a flag, a list or a section."""
    return "[1,2]" if isinstance(value, str) else "not_a_number"


def kind(value: Any) -> str:
    return type(value).__name__


def yaml_leaves(values: dict[str, Any], path: str) -> list[tuple[str, Any]]:
    """(key, YAML value) of every key, sections and their keys alike (interpolations left out)."""
    out = []
    for k, v in values.items():
        if not (isinstance(v, str) and "${" in v) and v is not None:
            out.append((f"{path}{k}", v))
        if isinstance(v, dict):
            out += yaml_leaves(v, f"{path}{k}.")
    return out


def typed_fields(schema: type, path: str) -> list[tuple[str, Any]]:
    """(key, type) of every field, nested sections' fields included."""
    out = []
    for name, hint in typing.get_type_hints(schema).items():
        out.append((f"{path}{name}", hint))
        sub = nested(schema, name)
        if sub is not None:
            out += typed_fields(sub, f"{path}{name}.")
    return out


def compose_refused(config: str, overrides: list[str], needle: str) -> str:
    """``compose`` raises a one-line ConfigError holding ``needle``: the message."""
    with pytest.raises(ConfigError) as info:
        compose(config, overrides)
    msg = str(info.value)
    assert needle in msg and "\n" not in msg, msg
    return msg


def wrong_type_cases(group: str, option: str) -> list[tuple[str, str, str]]:
    """(key, wrong value, kind of the YAML value) to try on the option, at one compose each: the
    options take turns through their keys (read from the YAML, not the schema), and the first
    option of the brief's groups holding a kind of value also tries a key of that kind, so every
    kind is tried whatever other groups come and go."""
    keys = yaml_leaves(option_yaml(group, option)[0], f"{package(group, option)}.")
    if not keys:  # an option of no keys (logger=csv)
        return []
    picks = [keys[OPTIONS.index((group, option)) % len(keys)]]
    for k in sorted({kind(v) for _, v in keys}):
        first = next(
            go for go in OPTIONS if go[0] in BRIEF and k in {kind(v) for _, v in yaml_leaves(option_yaml(*go)[0], "")}
        )
        if first == (group, option) and k not in {kind(v) for _, v in picks}:
            picks.append(next((key, v) for key, v in keys if kind(v) == k))
    # lists are typed on two paths (settings tuples through schema_of, curve boxes through
    # curve_schema): every list key is tried
    picks += [(key, v) for key, v in keys if kind(v) == "list" and (key, v) not in picks]
    return [(key, wrong_value(v), kind(v)) for key, v in picks]


def test_wrong_type_cases_cover_every_kind_of_value():
    kinds = {kind(v) for g, o in OPTIONS if g in BRIEF for _, v in yaml_leaves(option_yaml(g, o)[0], f"{g}.")}
    assert {"str", "int", "float", "bool", "list", "dict"} <= kinds
    assert {c[2] for g, o in OPTIONS if g in BRIEF for c in wrong_type_cases(g, o)} == kinds


@pytest.mark.parametrize("group,option", OPTIONS)
def test_unknown_key_wrong_type_and_deletion_are_refused(group, option):
    root, select = primary(group), f"{group}={option}"
    keys = typed_fields(schema_for(group, option), f"{package(group, option)}.")
    sections = [f"{package(group, option)}."] + [f"{k}." for k, h in keys if dataclasses.is_dataclass(h)]
    # an unknown key: a plain override fails in Hydra's struct mode, a '+' one (which Hydra lets
    # through) in check_strict; the options take turns, nested sections always get the '+'
    plus = "+" if OPTIONS.index((group, option)) % 2 else ""
    for section in sections:
        compose_refused(root, [select, f"{plus}{section}no_such_key=1"], f"unknown config key '{section}no_such_key'")
        plus = "+"
    for key, value, _ in wrong_type_cases(group, option):
        msg = compose_refused(root, [select, f"{key}={value}"], key)
        assert msg.startswith(f"{key}="), msg
    for section in sections:  # the last field of each section (a section of no keys has none)
        own = [k for k, _ in keys if k.startswith(section) and "." not in k[len(section) :]]
        if own:
            compose_refused(root, [select, f"~{own[-1]}"], f"{own[-1]} cannot be deleted")


# ---- sweeps ----------------------------------------------------------------------------------------
def test_sweep_range_expands_like_hydra():
    assert sweep_jobs("train", ["seed=range(0,3)"]) == [["seed=0"], ["seed=1"], ["seed=2"]]


def test_sweep_lists_expand_to_the_cartesian_product():
    # Hydra's BasicSweeper: itertools.product over the swept overrides in command-line order
    assert sweep_jobs("train", ["a=1,2", "b=3,4"]) == [["a=1", "b=3"], ["a=1", "b=4"], ["a=2", "b=3"], ["a=2", "b=4"]]
    # a fixed override is part of every job, in its place
    assert sweep_jobs("train", ["problem=P4", "seed=range(2)", "problem.t_th=1,4"]) == [
        ["problem=P4", "seed=0", "problem.t_th=1"],
        ["problem=P4", "seed=0", "problem.t_th=4"],
        ["problem=P4", "seed=1", "problem.t_th=1"],
        ["problem=P4", "seed=1", "problem.t_th=4"],
    ]


def test_sweep_of_a_bad_override_is_one_config_error():
    with pytest.raises(ConfigError) as info:
        sweep_jobs("train", ["seed=range(0,"])
    assert "range(0," in str(info.value) and "\n" not in str(info.value)


def test_family_schemas_have_plain_defaults_only():
    """A family's schema is made at run time (``curve_schema``), so the launchers (joblib, submitit)
    pickle it by value, and a field's ``default_factory`` does not survive that: the child's
    composition then fails on ``_MISSING_TYPE`` (the slow launcher tests). Every field, the box's
    too, has a plain default or none."""
    from dataclasses import MISSING, fields

    from uavrl.physics.curves import CURVES
    from uavrl.configuration.schema import curve_schema

    for name, cls in CURVES.items():
        schema = curve_schema(cls)
        box = next(f.type for f in fields(schema) if f.name == "box")
        for f in (*fields(schema), *fields(box)):
            assert f.default_factory is MISSING, (name, f.name)


SWEEPS = [
    (
        "plan",
        [
            "cell.N=3",
            "cell.channels=2",
            "cell.assignment=001,010,011",
            "curve=oval",
            "hydra.sweep.subdir=N${cell.N}_A${cell.assignment}",
        ],
    ),
    ("evaluate", ["max_plots=1,2", "coverage.dt=0.5,1", "hydra.sweep.subdir=${hydra.job.override_dirname}"]),
    ("evaluate", ["curve=spiral,oval", "max_plots=3"]),  # a swept group: every job composed in full
    ("evaluate", ["max_plots=1,2", "+foo=1"]),
]


@pytest.mark.parametrize("name, overrides", SWEEPS)
def test_a_sweep_composer_gives_every_job_the_config_compose_gives(name, overrides):
    """Guards the shared config of a sweep's jobs (composed once, the swept values set as Hydra sets
    them): each job's config, its hydra.overrides.task and override_dirname included, equals a
    full compose of that job; a refusal is the same line."""
    from uavrl.configuration.config import SweepComposer

    overrides = [*overrides, "hydra.run.dir=r", "hydra.sweep.dir=s"]  # no ${now:} that ticks between two composes
    swept = {o.split("=", 1)[0] for o in overrides if "," in o}
    composer = SweepComposer(name, swept)
    for job in sweep_jobs(name, overrides) if "+foo=1" not in overrides else [["max_plots=1", "+foo=1"]]:
        try:
            want = compose(name, job, return_hydra_config=True)
        except ConfigError as e:
            with pytest.raises(ConfigError) as got:
                composer.compose(job)
            assert str(got.value) == str(e)
            continue
        got = composer.compose(job)
        assert OmegaConf.to_container(got) == OmegaConf.to_container(want), job


def test_a_bad_swept_value_is_the_line_compose_gives():
    from uavrl.configuration.config import SweepComposer

    composer = SweepComposer("evaluate", {"coverage.grid_n"})
    composer.compose(["coverage.grid_n=21"])  # the shared config is composed
    with pytest.raises(ConfigError) as e:
        compose("evaluate", ["coverage.grid_n=abc"], return_hydra_config=True)
    with pytest.raises(ConfigError) as got:
        composer.compose(["coverage.grid_n=abc"])
    assert str(got.value) == str(e.value) and "coverage.grid_n" in str(e.value)
