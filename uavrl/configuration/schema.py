"""The typed schema of the config tree, registered in Hydra's ConfigStore.

Every option of every config group (``conf/<group>/<option>.yaml``) starts its defaults list with
``<schema>`` and ``_self_``; the schema is a dataclass *derived* from the settings class the option
configures (:func:`schema_of`: the same fields and types, no defaults, so the YAML stays the one
place of the user-facing defaults). Hydra then rejects, at compose time, an unknown key, a value of
the wrong type and a missing value; the ranges and cross-field rules live in the settings classes
beside their fields (:mod:`uavrl.core.settings`) and are checked when the objects are built.

Group options are found through registries, so a plugin's family, problem, agent or optimiser gets
its schema the same way as the built-in ones: ``curve/<name>_schema`` from the family's declared
parameters and options, ``problem/<kind>_schema``, ``agent/<name>_schema`` and
``optimizer/<name>_schema`` from the classes' ``Config``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields, make_dataclass
from functools import cache, lru_cache
from pathlib import Path
from types import UnionType
from typing import (
    Any,
    Dict,
    List,
    Optional,
    Protocol,
    TypeVar,
    Union,
    get_args,
    get_origin,
    get_type_hints,
)

from omegaconf import MISSING as REQUIRED
from omegaconf import DictConfig, OmegaConf

from uavrl.core.errors import ConfigError, config_error_line
from uavrl.core.settings import Settings, field_types


def _omegaconf_type(hint: Any) -> Any:
    """The OmegaConf-compatible type of a settings field (tuples become lists, dataclasses schemas)."""
    origin = get_origin(hint)
    if origin in (tuple, list):
        args = [a for a in get_args(hint) if a is not Ellipsis]
        return List[_omegaconf_type(args[0]) if args else Any]  # noqa: UP006 (OmegaConf needs typing.List)
    if origin is dict:
        return Dict[str, _omegaconf_type(get_args(hint)[1])]  # noqa: UP006
    if origin in (Union, UnionType):
        args = [a for a in get_args(hint) if a is not type(None)]
        return Optional[_omegaconf_type(args[0])] if len(args) == 1 else Any  # noqa: UP045
    if dataclasses.is_dataclass(hint):
        return schema_of(hint)
    return hint


@cache
def schema_of(cls: type) -> type:
    """A dataclass with the fields and types of settings class ``cls`` and no defaults (every key
    must come from the YAML: OmegaConf's ``???``, which survives the pickling that launchers do),
    not frozen (so overrides apply). ``ClassVar`` attributes are skipped."""
    hints = get_type_hints(cls)
    spec = [(f.name, _omegaconf_type(hints[f.name]), field(default=REQUIRED)) for f in fields(cls) if f.init]
    return make_dataclass(f"{cls.__name__}Schema", spec)


@cache
def curve_schema(curve_cls: type) -> type:
    """Schema of ``conf/curve/<name>.yaml``: ``name``, one float per parameter (the default
    design), one string per convention option, ``search`` (the searched parameters; null: the
    family's own), ``per_uav`` (schedule groups made per-UAV design parameters), each group's N
    values (``T``, ``theta``; []: the family's schedule), the family's own value groups
    (``Curve.groups``, lists; []: their defaults) and settings (``Curve.extras``), and ``box`` with
    a [low, high] list per parameter (one per group for the grouped ones).

    The flight period ``tau`` that the base class gives every family has its defaults here
    (``tau``, ``box.tau`` from :data:`uavrl.physics.curves.base.TAU` or the family's own
    declaration), so a family's YAML may leave it out; every other key must come from the YAML."""
    tau = curve_cls.params[curve_cls.tau_index]
    # box.tau: null stands for the declared box (a plain default survives the launchers' pickling)
    box = make_dataclass(
        f"{curve_cls.__name__}BoxSchema",
        [
            (p.name, Optional[List[float]], field(default=None))
            if p is tau  # noqa: UP006, UP045
            else (p.name, List[float], field(default=REQUIRED))
            for p in curve_cls.params
        ]
        + [
            (g, Optional[List[float]], field(default=None))  # noqa: UP006, UP045
            for g in (*curve_cls.per_uav_groups, *curve_cls.groups)
        ],
    )
    spec: list[tuple[str, Any, Any]] = [("name", str, field(default=REQUIRED))]
    spec += [
        (p.name, float, field(default=p.default) if p is tau else field(default=REQUIRED)) for p in curve_cls.params
    ]
    spec += [(k, str, field(default=REQUIRED)) for k in curve_cls.options]
    spec += [(e.name, e.kind, field(default=REQUIRED)) for e in curve_cls.extras]
    spec += [("search", Optional[List[str]], field(default=None))]  # noqa: UP006, UP045
    # per-UAV schedules (uavrl.physics.curves.base.PER_UAV): the groups, then each group's N values
    # ([]: the family's own schedule at its default design; box: the declared box)
    # (plain None defaults: a default_factory does not survive the launchers' pickling of this class)
    spec += [("per_uav", Optional[List[str]], field(default=None))]  # noqa: UP006, UP045
    spec += [
        (g, Optional[List[float]], field(default=None))  # noqa: UP006, UP045
        for g in (*curve_cls.per_uav_groups, *curve_cls.groups)
    ]
    spec += [("box", box, field(default=REQUIRED))]
    return make_dataclass(f"{curve_cls.__name__}Schema", spec)


# ---- group providers: option name -> the settings class (or schema) it is validated against --------
class Provider(Protocol):
    """A config group's options: their schemas (called), the settings class that validates a
    composed section of the group, and that validation (:func:`uavrl.configuration.config.check_sections`)."""

    def __call__(self) -> dict[str, type]: ...

    def settings_for(self, node: DictConfig) -> type | None: ...

    def check(self, node: Any, key: str) -> None: ...


class _Checked:
    """The check of a group with one settings class per composed section (:meth:`settings_for`)."""

    def settings_for(self, node: Any) -> type | None:
        raise NotImplementedError

    def check(self, node: Any, key: str) -> None:
        """Build the section's settings (ConfigError, one line, for a value out of range); a section
        no class validates here (a family's design, an unset optional group) is left to its user."""
        cls = self.settings_for(node) if isinstance(node, DictConfig) else None
        if cls is not None:
            settings(cls, node, key)


class _Family(_Checked):
    """The ``curve`` group: one schema per registered family (its keys are the family's design,
    validated with it by :func:`uavrl.configuration.experiment.build_curve`, so it has no settings class here)."""

    def __call__(self) -> dict[str, type]:
        from uavrl.physics.curves import CURVES

        return {name: curve_schema(cls) for name, cls in CURVES.items()}

    def settings_for(self, node: DictConfig) -> type | None:
        return None


@dataclass(frozen=True)
class _Single(_Checked):
    """A group of one settings class (``module:name``), stored as option ``option``."""

    module: str
    name: str
    option: str

    def __call__(self) -> dict[str, type]:
        return {self.option: schema_of(self.settings_for(None))}

    def settings_for(self, node: DictConfig | None) -> type | None:
        """The settings class of the group (whatever ``node`` holds)."""
        import importlib

        return getattr(importlib.import_module(self.module), self.name)


@dataclass(frozen=True)
class _Registry(_Checked):
    """A group whose options are the classes of a :class:`~uavrl.core.registry.Registry` (``module:name``),
    each validated by its ``Config``."""

    module: str
    name: str

    def _registry(self) -> Any:
        import importlib

        return getattr(importlib.import_module(self.module), self.name)

    def __call__(self) -> dict[str, type]:
        return {key: schema_of(cls.Config) for key, cls in self._registry().items()}

    def settings_for(self, node: DictConfig) -> type | None:
        """The ``Config`` of the class ``node``'s key (``name``, ``kind``) names; None for a name no
        class registered (the entry point refuses it, naming the registered ones)."""
        reg = self._registry()
        cls = reg.get(node.get(reg.key)) if isinstance(node, DictConfig) else None
        return None if cls is None else cls.Config


@dataclass(frozen=True)
class _Several(_Registry):
    """A group of which a config may select several options at once (``logger=[csv,wandb]``): each
    option's section sits under its own name (``logger.<name>``, the option's package header), and
    ``module:chooser`` reads the names selected and validates each section."""

    chooser: str = "chosen"

    def settings_for(self, node: DictConfig) -> type | None:
        return None  # (several classes: :meth:`check`)

    def check(self, node: Any, key: str) -> None:
        import importlib

        getattr(importlib.import_module(self.module), self.chooser)(node)


GROUPS: dict[str, Provider] = {
    "scenario": _Single("uavrl.physics.scenario", "Scenario", "scenario"),
    "energy": _Single("uavrl.physics.evaluator", "EnergySpec", "energy"),
    "coverage": _Single("uavrl.physics.coverage", "CoverageSpec", "coverage"),
    "flight": _Single("uavrl.physics.flight", "FlightSpec", "flight"),
    "curve": _Family(),
    "problem": _Registry("uavrl.problems", "PROBLEMS"),
    "limits": _Single("uavrl.shell.resources", "Limits", "limits"),
    "env": _Single("uavrl.envs.env_settings", "EnvSettings", "env"),
    "train": _Single("uavrl.solvers.training_parts", "TrainSettings", "train"),
    "logger": _Several("uavrl.shell.loggers", "LOGGERS"),
    "agent": _Registry("uavrl.agents", "ALGORITHMS"),
    "scan": _Single("uavrl.solvers.refined_grid", "ScanSettings", "scan"),
    "optimizer": _Registry("uavrl.optimizers", "OPTIMIZERS"),
    "compare": _Single("uavrl.compare.settings", "CompareSettings", "compare"),
    "pareto": _Single("uavrl.solvers.front", "ParetoSettings", "pareto"),
    "reproduce": _Single("uavrl.reproduce.reproduce_settings", "ReproduceSettings", "reproduce"),
    "plan": _Single("uavrl.plan.settings", "PlanSettings", "plan"),
    "case": _Single("uavrl.configuration.experiment", "CaseSettings", "case"),
    "context": _Single("uavrl.amortize.context", "ContextSettings", "context"),
}
"""Config group -> its options' schemas, stored in ConfigStore as ``<group>/<option>_schema``."""


# ---- the primary configs ------------------------------------------------------------------------
ROOT_CLASSES: dict[str, str] = {
    "evaluate": "uavrl.evaluate:EvaluateConfig",
    "paper_check": "uavrl.paper_check:PaperCheckConfig",
    "train": "uavrl.solvers.training:TrainConfig",
    "scan": "uavrl.solvers.ground_truth:ScanConfig",
    "optimize": "uavrl.solvers.baseline:OptimizeConfig",
    "compare": "uavrl.compare.settings:CompareConfig",
    "frontier": "uavrl.frontier:FrontierConfig",
    "reproduce": "uavrl.reproduce.reproduce_settings:ReproduceConfig",
    "plan": "uavrl.plan.settings:PlanConfig",
    "amortize": "uavrl.amortize.train:AmortizeConfig",
    "amortize_query": "uavrl.amortize.query:QueryConfig",
    "amortize_judge": "uavrl.amortize.judge:JudgeConfig",
}
"""Primary config name -> its root settings class."""


@lru_cache(maxsize=None)
def entry_groups(config_name: str) -> tuple[str, ...]:
    """The config groups primary config ``config_name`` composes, read from the defaults list of
    ``conf/<config_name>.yaml`` (their one source; ``--help`` and the schema registration use it)."""
    node = OmegaConf.load(config_dir() / f"{config_name}.yaml")
    out = []
    for item in node.get("defaults", []):
        if isinstance(item, DictConfig):
            for key in item.keys():
                if not str(key).startswith("override ") and key in GROUPS:
                    out.append(str(key))
    return tuple(out)


def roots() -> dict[str, tuple[str, tuple[str, ...]]]:
    """Primary config name -> (its root settings class, the groups it composes)."""
    return {name: (target, entry_groups(name)) for name, target in ROOT_CLASSES.items()}


def root_class(config_name: str) -> type:
    """The settings class of a primary config (``conf/<config_name>.yaml``)."""
    import importlib

    module, _, name = ROOT_CLASSES[config_name].partition(":")
    return getattr(importlib.import_module(module), name)


def register_schemas(config_name: str) -> None:
    """Store the root schema of ``config_name`` and the schemas of every option of its groups
    (plugins included: call after :func:`uavrl.core.plugins.load_plugins`)."""
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    for group in entry_groups(config_name):
        for option, schema in GROUPS[group]().items():
            cs.store(group=group, name=f"{option}_schema", node=schema)
    cs.store(name=f"{config_name}_schema", node=schema_of(root_class(config_name)))


def check_strict(cfg: DictConfig, path: str = "") -> None:
    """Reject keys that no schema declares (Hydra's ``+key=value`` adds them past the schema)."""
    declared = OmegaConf.get_type(cfg)
    names = {f.name for f in fields(declared)} if dataclasses.is_dataclass(declared) else None
    for key in cfg.keys():
        full = f"{path}{key}"
        if key == "hydra" and not path:
            continue
        if names is not None and key not in names:
            allowed = ", ".join(sorted(names)) or "none (the section takes no keys)"
            raise ConfigError(f"unknown config key '{full}': allowed {allowed}")
        node = cfg._get_node(key)  # noqa: SLF001 (the node itself, without resolving its value)
        if isinstance(node, DictConfig):
            check_strict(node, f"{full}.")


# ---- the config tree, and settings built from its nodes (uavrl.configuration.config re-exports them) ----------
def config_dir() -> Path:
    """The config tree: ``uavrl/conf`` inside an installed package, else the checkout's ``conf/``."""
    package = Path(__file__).resolve().parent.parent  # uavrl/
    installed = package / "conf"
    return installed if installed.is_dir() else package.parent / "conf"


def hydra_errors() -> tuple[type[BaseException], ...]:
    """The exceptions Hydra and OmegaConf raise for a config or command line they cannot use."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    return (HydraException, OmegaConfBaseException, ValueError, KeyError, TypeError, AttributeError, IndexError)


S = TypeVar("S", bound=Settings)


def settings(cls: type[S], node: Any, key: str) -> S:
    """Build settings class ``cls`` from the config node at ``key`` (re-typed by its schema)."""
    if not isinstance(node, DictConfig):
        raise ConfigError(f"{key}: expected a config section, got {node!r}")
    typed = typed_container(node, schema_of(cls), key)
    return construct(cls, typed, key)


@lru_cache(maxsize=None)
def _structured(schema: type) -> DictConfig:
    """``OmegaConf.structured(schema)``, built once per schema (read-only: merges copy it)."""
    cfg = OmegaConf.structured(schema)
    OmegaConf.set_readonly(cfg, True)
    return cfg


def typed_container(node: DictConfig, schema: type, key: str) -> dict[str, Any]:
    """``node`` merged onto ``schema`` (types, strict keys, no missing values) as a plain dict."""
    try:
        merged = OmegaConf.merge(_structured(schema), node)  # merge copies its first argument
        check_strict(merged, f"{key}." if key else "")
        return OmegaConf.to_container(merged, resolve=True, throw_on_missing=True)
    except ConfigError:
        raise
    except hydra_errors() as exc:
        line = config_error_line(exc)
        raise ConfigError(line if line.startswith(key) or "'" + key in line else f"{key}: {line}") from None


def construct(cls: type[S], values: dict[str, Any], key: str) -> S:
    """``cls(**values)``, building nested settings classes field by field."""
    hints = field_types(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if not f.init or f.name not in values:
            continue
        v = values[f.name]
        sub = hints[f.name]
        if isinstance(sub, type) and issubclass(sub, Settings) and isinstance(v, dict):
            v = construct(sub, v, f"{key}.{f.name}")
        kwargs[f.name] = v
    return cls(**kwargs)
