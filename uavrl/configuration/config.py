"""Composing the config tree (``conf/``): typed, strict, every sweep job checked before any runs.

:func:`compose` is Hydra's compose with the schemas of :mod:`uavrl.configuration.schema` registered (plugins
loaded first), strict keys, and every interpolation resolved; any problem is one
:class:`~uavrl.core.errors.ConfigError` line. :func:`sweep_jobs` expands a ``-m`` command line into its
jobs with Hydra's own override parser and basic sweeper, so an entry point can validate every
combination before the first job starts. :func:`settings` builds a settings object from a config
node, re-applying its schema (configs read back from a run folder are untyped YAML).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from uavrl.core.errors import ConfigError, config_error_line
from uavrl.core.plugins import load_plugins
from uavrl.configuration.schema import GROUPS, check_strict, config_dir, entry_groups, hydra_errors, register_schemas
from uavrl.configuration.schema import construct, settings, typed_container  # noqa: F401 (moved to uavrl.configuration.schema; imported from here)


def compose(config_name: str, overrides: list[str], return_hydra_config: bool = False) -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` with command-line ``overrides``; ConfigError on any problem.

    The result is strict (no key the schemas do not declare) and fully resolved."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    load_plugins()
    check_groups(config_name, overrides)
    register_schemas(config_name)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
            cfg = hydra_compose(config_name, overrides=list(overrides), return_hydra_config=return_hydra_config)
        return _finish(cfg, overrides, return_hydra_config)
    except ConfigError:
        raise
    except hydra_errors() as exc:
        line = (
            _null_deletion(config_name, overrides, exc)
            or _missing_option(config_name, overrides, exc)
            or _foreign_case(config_name, overrides, exc)
        )
        raise ConfigError(line or config_error_line(exc)) from None
    finally:
        GlobalHydra.instance().clear()


def check_groups(config_name: str, overrides: list[str]) -> None:
    """Refuse ``group=option`` of a config group (:data:`uavrl.configuration.schema.GROUPS`) that
    ``conf/<config_name>.yaml`` does not compose (``case=P1`` for uavrl.plan, which poses no
    problem): one line naming its groups and the entry points whose configs compose that group.
    (Hydra's own message would suggest ``+group=option``, which cannot work either.)"""
    from uavrl.configuration.schema import roots

    own = entry_groups(config_name)
    for o in overrides:
        if o.startswith("-") or "=" not in o:
            continue
        key = o.split("=", 1)[0].lstrip("+~").split("@", 1)[0]
        if key == "case" and key not in own:
            raise ConfigError(no_case_line(config_name, o))
        if key in GROUPS and key not in own:
            users = sorted(f"uavrl.{n}" for n, (_, groups) in roots().items() if key in groups)
            raise ConfigError(
                f"{o}: python -m uavrl.{config_name} composes no {key} group (its groups: "
                f"{', '.join(own)}); the entry points with a {key} group: {', '.join(users)}"
            )


NO_CASE: dict[str, str] = {
    "plan": "poses none: it plans every family over a grid of cells (pick a preset with plan=)",
    "reproduce": "sets the problem and family of each of its jobs (reproduce.problems, reproduce.curves; "
    "pick a preset with reproduce=)",
    "paper_check": "poses none: it audits every row of the paper's tables",
    "bench": "poses none: it times fixed settings of the evaluator and the update step (--quick, --curves)",
}
"""Why an entry point takes no case (a case, ``conf/case/``, is one problem on one family): the tail
of its refusal. Every other entry point composes the ``case`` group: train, scan, optimize and
compare solve the case's problem; evaluate and frontier report its verdict on their designs."""


def no_case_line(entry: str, override: str) -> str:
    """The one line refusing ``override`` (``case=<name>``) of ``python -m uavrl.<entry>``, which
    composes no case group: why (:data:`NO_CASE`) and the entry points that take one."""
    from uavrl.configuration.schema import roots

    takes = sorted(f"uavrl.{n}" for n, (_, groups) in roots().items() if "case" in groups)
    why = NO_CASE.get(entry, "composes no case group")
    return (
        f"{override}: a case (conf/case/) is one problem on one family, and python -m uavrl.{entry} {why}; "
        f"the entry points that take a case: {', '.join(takes)}"
    )


def _finish(cfg: DictConfig, overrides: list[str], return_hydra_config: bool) -> DictConfig:
    """What :func:`compose` does after Hydra: strict keys, deletions, every interpolation resolved."""
    check_strict(cfg)
    _check_deletions(cfg, overrides)
    hydra_node = cfg.get("hydra") if return_hydra_config else None
    OmegaConf.set_struct(cfg, False)
    if hydra_node is not None:
        cfg.pop("hydra")
    resolve_each(cfg)
    if hydra_node is not None:
        cfg["hydra"] = hydra_node
        resolve_keys(cfg, RUN_FOLDER_KEYS)
    return cfg


class SweepComposer:
    """Composes the jobs of one ``-m`` sweep (``return_hydra_config``): the config :func:`compose`
    gives for each, composing once what the jobs share.

    Hydra builds a config from its defaults list (which only config-group choices change), then sets
    each plain ``key=value`` override on it (``ConfigLoaderImpl._apply_overrides_to_config``). A job
    whose swept overrides are all plain values of keys that are no config group is therefore the
    sweep's shared config (composed once, with the job's other overrides) with those values set the
    way Hydra sets them, and its ``hydra.overrides.task`` and ``hydra.job.override_dirname`` written
    as Hydra writes them; any other job (a swept group, ``+``, ``~``, a ``hydra.*`` key) is composed
    in full. ``tests/test_config.py`` checks both give the same config."""

    def __init__(self, config_name: str, swept: set[str]) -> None:
        self.config_name = config_name
        self.swept = swept
        self._raw: dict[tuple[str, ...], DictConfig] = {}

    def _plain(self, override: str) -> bool:
        key = override.split("=", 1)[0]
        return "=" in override and key.replace(".", "").replace("_", "").isalnum() and not key.startswith("hydra")

    def compose(self, job: list[str]) -> DictConfig:
        varying = [o for o in job if o.split("=", 1)[0] in self.swept]
        fixed = tuple(o for o in job if o not in varying)
        if not varying or not all(self._plain(o) for o in varying):
            return compose(self.config_name, job, return_hydra_config=True)
        try:
            raw = self._raw.get(fixed)
            if raw is None:
                raw = self._raw[fixed] = self._hydra_compose(list(fixed))
            choices = raw.hydra.runtime.choices
            if any(o.split("=", 1)[0] in choices for o in varying):  # a config group: composed in full
                return compose(self.config_name, job, return_hydra_config=True)
            return _finish(self._apply(raw, job, varying), job, True)
        except ConfigError:
            raise
        except hydra_errors() as exc:
            raise ConfigError(config_error_line(exc)) from None

    def _hydra_compose(self, overrides: list[str]) -> DictConfig:
        from hydra import compose as hydra_compose
        from hydra import initialize_config_dir
        from hydra.core.global_hydra import GlobalHydra

        load_plugins()
        register_schemas(self.config_name)
        GlobalHydra.instance().clear()
        try:
            with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
                return hydra_compose(self.config_name, overrides=overrides, return_hydra_config=True)
        finally:
            GlobalHydra.instance().clear()

    @staticmethod
    def _apply(raw: DictConfig, job: list[str], varying: list[str]) -> DictConfig:
        import copy

        from hydra.core.override_parser.overrides_parser import OverridesParser

        from uavrl.configuration.hydra_adapter import apply_overrides, overrides_dirname

        cfg = copy.deepcopy(raw)
        parser = OverridesParser.create()
        apply_overrides(parser.parse_overrides(varying), cfg)
        app = [o for o in parser.parse_overrides(job) if not o.is_hydra_override()]
        cfg.hydra.overrides.task = [o.input_line for o in app]
        conf = cfg.hydra.job.config.override_dirname
        cfg.hydra.job.override_dirname = overrides_dirname(app, conf.kv_sep, conf.item_sep, list(conf.exclude_keys))
        return cfg


def _null_deletion(config_name: str, overrides: list[str], exc: BaseException) -> str | None:
    """Hydra refuses ``~key`` of a key whose value is null as "does not exist"; such a key exists
    (its null means "the default"): the line for it, as for any key every run needs (else None)."""
    import re

    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    m = re.search(r"Could not delete from config\. '([^']+)' does not exist", str(exc))
    if not m:
        return None
    key = m.group(1)
    rest = [o for o in overrides if o.split("=", 1)[0] != f"~{key}"]
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
            cfg = hydra_compose(config_name, overrides=rest)
    except hydra_errors():
        return None
    parent, _, leaf = key.rpartition(".")
    node = OmegaConf.select(cfg, parent, throw_on_missing=False) if parent else cfg
    if isinstance(node, DictConfig) and leaf in node:
        return f"~{key}: {key} cannot be deleted: every run needs it (set {key}=... instead)"
    return None


def _missing_option(config_name: str, overrides: list[str], exc: BaseException) -> str | None:
    """Hydra names no options for an unknown entry of a list of a group (``logger=[csv,nope]``):
    the line that names them, as for a single option (else None)."""
    from hydra.errors import MissingConfigException

    e = next((e for e in (exc, exc.__cause__, exc.__context__) if isinstance(e, MissingConfigException)), None)
    if e is None or e.options is not None or not e.missing_cfg_file:
        return None
    group, _, name = e.missing_cfg_file.rpartition("/")
    listed = any(
        o.split("=", 1)[0].lstrip("+") == group
        and o.split("=", 1)[1].strip().startswith("[")
        and name in o.split("=", 1)[1].strip("[] ").replace(" ", "").split(",")
        for o in overrides
        if "=" in o
    )
    if group not in entry_groups(config_name) or not listed:  # (a missing schema: config_error_line's line)
        return None
    return f"unknown option {group}={name}: allowed {', '.join(group_options(config_name, group, overrides))}"


def _case_groups(case: str, overrides: list[str]) -> set[str] | None:
    """The groups case ``case`` overrides (``override /problem: P1`` ...), read from its YAML in the
    package's config tree or a ``file://`` folder of ``hydra.searchpath``; None where it is not found."""
    folders = [config_dir()]
    for o in overrides:
        if o.startswith("hydra.searchpath="):
            folders += [
                Path(x.strip()[len("file://") :])
                for x in o.split("=", 1)[1].strip("[] ").split(",")
                if x.strip().startswith("file://")
            ]
    path = next((f / "case" / f"{case}.yaml" for f in folders if (f / "case" / f"{case}.yaml").is_file()), None)
    if path is None:
        return None
    defaults = OmegaConf.to_container(OmegaConf.load(path)).get("defaults") or []
    return {
        str(k).removeprefix("override ").lstrip("/")
        for d in defaults
        if isinstance(d, dict)
        for k in d
        if str(k).startswith("override ")
    }


def case_key_tail(line: str, overrides: list[str]) -> str:
    """Where the unknown key of ``line`` ("unknown config key 'problem.t_th'") is one the selected case
    sets (``case=P4_oval`` sets ``problem.t_th`` for its P4, which ``problem=P1`` does not have): a tail
    saying so, to append to the line; else ""."""
    import re

    m = re.search(r"unknown config key '([^']+)'", line)
    case = next((o.split("=", 1)[1] for o in overrides if o.startswith("case=")), None)
    path = config_dir() / "case" / f"{case}.yaml" if case else None
    if not m or path is None or not path.is_file():
        return ""
    if OmegaConf.select(OmegaConf.load(path), m.group(1), default=None) is None:
        return ""
    group = m.group(1).split(".", 1)[0]
    return (
        f" (case={case} sets {m.group(1)} for the {group} it picks, which the {group}= beside it replaces: "
        f"keep the case's {group}, or leave the case out)"
    )


def _foreign_case(config_name: str, overrides: list[str], exc: BaseException) -> str | None:
    """A case (``case=<name>``) that overrides a group ``conf/<config_name>.yaml`` does not compose
    (Hydra: "Could not override 'agent'"): the line naming that group and the cases this entry point
    takes (else None)."""
    import re

    m = re.search(r"In 'case/([^']+)': Could not override '([^']+)'", str(exc))
    if not m:
        return None
    case, group = m.group(1), m.group(2).lstrip("/")
    own = set(entry_groups(config_name))
    takes = [
        c
        for c in group_options(config_name, "case", overrides)
        if (g := _case_groups(c, overrides)) is not None and g <= own
    ]
    return (
        f"case={case} sets {group}, which python -m uavrl.{config_name} does not compose: the cases it takes: "
        f"{', '.join(takes)}"
    )


def _check_deletions(cfg: DictConfig, overrides: list[str]) -> None:
    """Refuse ``~key`` of a key every run needs (the schemas declare every key as required)."""
    for o in overrides:
        if not o.startswith("~") or o.startswith("~hydra"):
            continue
        key = o[1:].split("=", 1)[0]
        parent, _, leaf = key.rpartition(".")
        node = OmegaConf.select(cfg, parent, throw_on_missing=False) if parent else cfg
        if isinstance(node, DictConfig) and (leaf not in node or OmegaConf.is_missing(node, leaf)):
            raise ConfigError(f"{o}: {key} cannot be deleted: every run needs it (set {key}=... instead)")


RUN_FOLDER_KEYS = ("hydra.run.dir", "hydra.sweep.dir")
"""The folder names Hydra resolves only when it creates them: resolved at compose time, so a name
that cannot resolve (``hydra.run.dir=${nope}``, ``~seed`` under the default name) is one line."""


def _resolve_one(cfg: DictConfig | ListConfig, key: str | int, full: str) -> None:
    """Resolve the interpolation at ``cfg[key]`` in place; ConfigError naming ``full`` if it fails."""
    if not OmegaConf.is_interpolation(cfg, key):
        return
    raw = cfg._get_node(key)._value()  # noqa: SLF001 (the interpolation's text, for the message)
    try:
        cfg[key] = cfg[key]
    except hydra_errors() as exc:
        msg = config_error_line(exc)
        raise ConfigError(f"{full}={raw!r}: {msg.split(': ', 1)[-1] if msg.startswith(full) else msg}") from None


def resolve_keys(cfg: DictConfig, keys: tuple[str, ...]) -> None:
    """Resolve the interpolations of the dotted ``keys`` of ``cfg`` in place (ConfigError naming one)."""
    for full in keys:
        parent, _, leaf = full.rpartition(".")
        node = OmegaConf.select(cfg, parent, throw_on_missing=False) if parent else cfg
        if isinstance(node, DictConfig) and leaf in node:
            _resolve_one(node, leaf, full)


def group_options(config_name: str, group: str, overrides: list[str]) -> list[str]:
    """The options of config group ``group`` as ``conf/<config_name>.yaml`` composed with ``overrides``
    sees them: the package's and those of every ``hydra.searchpath`` folder (plugins), schemas left out."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    load_plugins()
    register_schemas(config_name)
    GlobalHydra.instance().clear()
    searchpath = [o for o in overrides if o.startswith("hydra.searchpath=")]
    try:
        with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
            found = (
                GlobalHydra.instance()
                .config_loader()
                .get_group_options(group, config_name=config_name, overrides=searchpath)
            )
    except hydra_errors() as exc:
        raise ConfigError(config_error_line(exc)) from None
    finally:
        GlobalHydra.instance().clear()
    return sorted(o for o in found if not o.endswith("_schema"))


def resolve_each(cfg: DictConfig | ListConfig, path: str = "") -> None:
    """Resolve every interpolation in place; one that fails is a ConfigError naming its key."""
    keys = list(cfg.keys()) if isinstance(cfg, DictConfig) else list(range(len(cfg)))
    for key in keys:
        full = f"{path}{key}" if isinstance(cfg, DictConfig) else f"{path[:-1]}[{key}]"
        _resolve_one(cfg, key, full)
        node = cfg._get_node(key)  # noqa: SLF001
        if isinstance(node, (DictConfig, ListConfig)):
            resolve_each(node, f"{full}.")


def is_sweep_override(text: str) -> bool:
    """Whether one command-line override sweeps (``a=1,2``, ``seed=range(3)``, ``x=glob(*)``)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        return OverridesParser.create().parse_override(text).is_sweep_override()
    except Exception as exc:
        raise ConfigError(config_error_line(exc)) from None


def _loader() -> Any:
    from uavrl.configuration.hydra_adapter import config_loader

    return config_loader(str(config_dir()))


def expand_globs(config_name: str, argv: list[str]) -> list[str]:
    """``argv`` with each ``group=glob(...)`` sweep written out as the options it matches, less
    the schemas (``curve=glob(*)`` is ``curve=oval,spiral``, not ``oval_schema``...), so the jobs
    validated are the jobs Hydra launches. A glob that matches no option is a ConfigError."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import ValueType

    out = []
    for a in argv:
        if a.startswith("-") or "glob(" not in a:
            out.append(a)
            continue
        load_plugins()
        register_schemas(config_name)
        try:
            o = OverridesParser.create(config_loader=_loader()).parse_overrides([a])[0]
            options = (
                [v for v in o.sweep_string_iterator() if not v.endswith("_schema")]
                if o.value_type == ValueType.GLOB_CHOICE_SWEEP
                else None
            )
        except Exception as exc:
            raise ConfigError(config_error_line(exc)) from None
        if options is None:
            out.append(a)
        elif not options:
            raise ConfigError(
                f"{a}: the glob matches no option of {o.get_key_element()} (it sweeps config groups: "
                "curve=glob(*), optimizer=glob(c*) ...)"
            )
        else:
            out.append(f"{o.get_key_element()}={','.join(options)}")
    return out


def sweep_jobs(config_name: str, overrides: list[str]) -> list[list[str]]:
    """The override list of every job of a ``-m`` sweep, as Hydra's basic sweeper will launch them:
    ``hydra.sweeper.params`` of the config first, then the command line."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from uavrl.configuration.hydra_adapter import split_sweep

    fixed = [o for o in overrides if not is_sweep_override(o)]
    base = compose(config_name, fixed, return_hydra_config=True)
    params = base.hydra.sweeper.get("params") or {}
    args = [f"{k}={v}" for k, v in params.items()] + list(overrides)
    try:
        parsed = OverridesParser.create(config_loader=_loader()).parse_overrides(args)
        return split_sweep(parsed)
    except Exception as exc:
        raise ConfigError(config_error_line(exc)) from None


def check_sections(config_name: str, cfg: DictConfig, groups: tuple[str, ...]) -> None:
    """Build the settings class of each section ``groups`` names of a composed
    ``conf/<config_name>.yaml`` (in the order of its defaults list), so a value out of range or a
    rule within one group is one ConfigError line before the entry point builds anything. They are
    the sections the entry point always validates itself (:attr:`uavrl.shell.app.Entry.sections`): it
    builds them again where it needs them; a registry's name nobody registered is its to refuse.
    These classes import no torch (uavrl/core/lazy.py): such a refusal costs the composition alone
    (docs/performance.md, "Start-up")."""
    for group in (g for g in entry_groups(config_name) if g in groups):
        GROUPS[group].check(cfg.get(group), group)
