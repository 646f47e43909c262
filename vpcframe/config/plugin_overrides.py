"""Checks of the command-line overrides that target plugin sections, made before Hydra composes.

:func:`apply_plugin_switches` copies ``plugins.disable=[...]`` into
``$VPCFRAME_DISABLE_PLUGINS`` (launched jobs inherit it); :func:`check_choices` fails an unknown
choice (``strategy=locaton``) with the list and a "did you mean", a clashing one with the
overrides that pick a side; ``strategy.name=...`` is refused (the choice sets it). Hydra adds
any ``+strategy.<key>=...`` to the composed config (the plugin's dataclass cannot refuse it),
and rejects ``strategy.<key>=...`` with a hint to use ``+``. Neither says what the plugin
accepts. :func:`check_overrides` finds the plugins the overrides select (each choice of a
swept plugin group; from the command line and ``config.yaml``'s defaults, or by composing the
config when an experiment or an unusual group override may pick them) and, for every override
of a plugin key (``dataset.*``,
``strategy.*``, ``extractor.*``, ``metrics.<name>.*``, with or without ``+`` / ``++``), fails
with :class:`~vpcframe.plugins.keys.UnknownPluginKeyError` naming the plugin, its distribution,
the valid keys and the close ones, or with the plugin's
:class:`~vpcframe.plugins.registry.PluginLoadError` when the chosen plugin is broken (so the
load error wins over Hydra's ``Key 'K' is not in struct``).

:func:`check_plugin_sections` does the same on a composed config (``hydra.compose`` users);
:func:`vpcframe.plugins.registry.to_plugin_config` is strict as well, so a key that slips past
both (a ``+key`` in an experiment yaml) still fails before any work.
"""

from __future__ import annotations

import functools
import itertools
import os
from collections.abc import Iterable, Mapping, Sequence
from types import MappingProxyType
from typing import Any

from vpcframe.plugins.errors import selector
from vpcframe.plugins.keys import check_keys
from vpcframe.plugins.registry import PluginRegistry, UnknownPluginError, get_registry
from vpcframe.plugins.switches import DISABLE_ENV, parse_dist_list, split_selector

#: Config group → plugin kind.
GROUP_KIND = {"dataset": "dataset", "strategy": "strategy", "extractor": "extractor",
              "metrics": "metric"}

#: Options of the ``vpcframe`` command after which the config is not ours to re-compose.
_FOREIGN_CONFIG_OPTIONS = ("config_path", "config_name")


def _check_section(registry: PluginRegistry, group: str, metric: str | None, section: Any,
                   keys: Iterable[str]) -> None:
    kind = GROUP_KIND[group]
    prefix = f"metrics.{metric}" if metric else group
    if "name" in keys:
        chosen = section.get("name") if hasattr(section, "get") else None
        raise ValueError(f"{prefix}.name is not a settable key: the plugin is chosen with "
                         f"{selector(kind, str(chosen or 'NAME'))}, which sets it")
    name = section.get("name") if hasattr(section, "get") else None
    if not name:
        if metric:
            raise ValueError(f"{prefix}: no metric {metric!r} is selected; choose it with "
                             f"metrics=[...,{metric}]")
        return
    cls = registry.load(kind, str(name))  # a broken plugin: its PluginLoadError, here
    check_keys(list(keys), cls.config_class, prefix=prefix, kind=kind, name=str(name),
               distribution=registry.distribution(kind, str(name)))


def check_plugin_sections(cfg: Any, registry: PluginRegistry | None = None) -> None:
    """Every key of every plugin section of a composed config is a field of its plugin's
    config, and every chosen plugin loads; raise the first error otherwise."""
    registry = registry or get_registry()
    for group in ("dataset", "strategy", "extractor"):
        section = cfg.get(group)
        if section is not None:
            _check_section(registry, group, None, section, [str(k) for k in section if k != "name"])
    for metric, section in (cfg.get("metrics") or {}).items():
        _check_section(registry, "metrics", str(metric), section,
                       [str(k) for k in section if k != "name"])


def _split_key(key: str) -> tuple[str, str | None, str] | None:
    """``strategy.K`` → ``("strategy", None, "K")``; ``metrics.sr.topk`` → ``("metrics", "sr",
    "topk")``; ``None`` for a key outside the plugin sections or a whole section."""
    parts = key.split(".")
    if parts[0] not in GROUP_KIND:
        return None
    if parts[0] == "metrics":
        return ("metrics", parts[1], parts[2]) if len(parts) >= 3 else None
    return (parts[0], None, parts[1]) if len(parts) >= 2 else None


def _variants(overrides: Sequence[Any]) -> list[list[str]]:
    """Override lists without sweeps: every value of a swept plugin-group choice (their
    product), the first value of any other sweep; Hydra's own overrides left out."""
    options: list[list[str]] = []
    for o in overrides:
        if o.is_hydra_override():
            continue
        key = o.get_key_element()
        if o.is_sweep_override():
            values = list(o.sweep_string_iterator())
            if o.key_or_group not in GROUP_KIND:
                values = values[:1]
            options.append([f"{key}={v}" for v in values])
        else:
            options.append([o.input_line])
    return [list(combo) for combo in itertools.product(*options)]


def check_overrides(overrides: Sequence[str], registry: PluginRegistry | None = None,
                    config_dirs: Sequence[str] = ()) -> None:
    """Check the plugin-key overrides of a ``vpcframe`` command line (see the module docstring).

    ``config_dirs``: further config folders (``--config-dir``), searched like the command
    line's ``hydra.searchpath``. Does nothing when no override targets a plugin key, or when
    the overrides cannot be parsed or composed without them (Hydra then reports its own error).
    """
    from hydra import compose, initialize_config_module
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    registry = registry or get_registry()
    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
    except HydraException:
        return
    from vpcframe.config.store import register_configs

    register_configs(registry)
    search = _search_path(parsed, config_dirs)
    check_choices(parsed, registry, search)
    plugin_keys, rest = [], []
    for o in parsed:
        split = None if (o.is_hydra_override() or o.package is not None) else _split_key(o.key_or_group)
        (plugin_keys if split and not o.is_delete() else rest).append((o, split))
    if not plugin_keys:
        return
    # The common command line needs no composition; a folder of the user's on the search path
    # may hold anything (a yaml named like a plugin), so with one the config is composed.
    chosen = None if search else _choices_without_composing(parsed, registry)
    if chosen is not None:
        for _, (group, metric, key) in plugin_keys:
            if metric:
                section = {"name": metric} if metric in chosen["metrics"] else {}
                _check_section(registry, group, metric, section, [key])
                continue
            for name in chosen.get(group, []):
                _check_section(registry, group, None, {"name": name}, [key])
        return
    try:
        variants = _variants([o for o, _ in rest])
    except Exception:  # e.g. a glob() sweep: only Hydra's sweeper can expand it
        return
    for variant in variants:
        try:
            with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
                cfg = compose(config_name="config", overrides=[*variant, *search])
        except Exception:  # Hydra reports its own composition errors, with its own words
            return
        for _, (group, metric, key) in plugin_keys:
            section = cfg.metrics.get(metric) if metric else cfg.get(group)
            _check_section(registry, group, metric, section or {}, [key])


def _search_path(parsed: Sequence[Any], config_dirs: Sequence[str] = ()) -> list[str]:
    """One ``hydra.searchpath=[...]`` override (or none) with the command line's search path
    and the folders ``config_dirs``: where configs (a plugin's preset yaml, an experiment) join
    the groups' options."""
    entries: list[str] = []
    for o in parsed:
        if o.key_or_group == "hydra.searchpath":
            value = o.value()
            entries = [str(v) for v in (value if isinstance(value, list) else [value])]
    entries += [f"file://{os.path.abspath(d)}" for d in config_dirs]  # as Hydra adds it
    if not entries:
        return []
    quoted = ("'" + e.replace("\\", "\\\\").replace("'", "\\'") + "'" for e in entries)
    return [f"hydra.searchpath=[{','.join(quoted)}]"]


def _choices_without_composing(parsed: Sequence[Any],
                               registry: PluginRegistry) -> dict[str, list[str]] | None:
    """The plugins each plugin group selects (every choice of a swept group), read from the
    command line and ``config.yaml``'s defaults list, or ``None`` where only a composition can
    tell: an ``experiment`` (its defaults may pick plugins), a plugin group added, removed or
    placed with ``+``, ``++``, ``~`` or ``@package``, a swept ``metrics`` list, or a choice that
    is not a registered plugin's name (a config file in a search path)."""
    from hydra.core.override_parser.types import OverrideType

    chosen = {group: list(names) for group, names in _default_choices().items()}
    for o in parsed:
        if o.is_hydra_override():
            continue
        group = o.key_or_group
        if group == "experiment":
            return None
        if group not in GROUP_KIND:
            continue
        if o.type != OverrideType.CHANGE or o.package is not None:
            return None
        if group == "metrics" and o.is_sweep_override():
            return None
        chosen[group] = _choices(o)
    for group, names in chosen.items():
        selectable = set(registry.names(GROUP_KIND[group]))
        if any(name not in selectable for name in names):
            return None
    chosen.setdefault("metrics", [])
    return chosen


def _choices(o: Any) -> list[str]:
    """The option names an override of a plugin group chooses (every value of a sweep)."""
    if o.is_sweep_override():
        try:
            values = list(o.sweep_string_iterator())
        except Exception:  # a glob() or range sweep: Hydra's sweeper expands it
            return []
    else:
        values = [o.value()]
    out = []
    for value in values:
        items = value if isinstance(value, list) else [value]
        if isinstance(value, str) and value.startswith("[") and value.endswith("]"):
            items = [v.strip() for v in value[1:-1].split(",")]
        out += [str(v) for v in items if v not in (None, "")]
    return out


@functools.lru_cache(maxsize=1)
def _default_choices() -> Mapping[str, tuple[str, ...]]:
    """The plugin choices of ``vpcframe/conf/config.yaml``'s defaults list, by group (read once
    a process: the file ships with the package)."""
    from importlib.resources import files

    from omegaconf import OmegaConf

    defaults = OmegaConf.load(str(files("vpcframe.conf") / "config.yaml")).get("defaults", [])
    out: dict[str, tuple[str, ...]] = {}
    for item in defaults:
        if hasattr(item, "items"):
            for group, value in item.items():
                if group in GROUP_KIND and value is not None:
                    out[group] = tuple(str(v) for v in (value if not isinstance(value, str) else [value]))
    return MappingProxyType(out)


def check_choices(parsed: Sequence[Any], registry: PluginRegistry,
                  search: Sequence[str] = ()) -> None:
    """Every plugin chosen on the command line (``strategy=X``, ``metrics=[...]``, swept or not)
    is an option of its group; else the registry's error: unknown (the list and the close
    names), clashing (the overrides that pick each side), broken. ``search``: the
    ``hydra.searchpath`` override whose configs are options too (:func:`_search_path`)."""
    from hydra import initialize_config_module
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra

    chosen = [(o.key_or_group, name) for o in parsed
              if o.key_or_group in GROUP_KIND and o.package is None and not o.is_delete()
              and not o.is_hydra_override() for name in _choices(o)]
    if not any(o.key_or_group == "experiment" for o in parsed):  # an experiment may override them
        chosen += [(group, name) for group, names in _default_choices().items()
                   if group not in {g for g, _ in chosen} for name in names]
    with initialize_config_module(version_base="1.3", config_module="vpcframe.conf"):
        loader = GlobalHydra.instance().config_loader()
        listed = (lambda g: loader.get_group_options(g, config_name="config", overrides=list(search))
                  ) if search else loader.get_group_options
        options = {group: set(listed(group)) for group in {g for g, _ in chosen}}
    for group, name in chosen:
        if name in options[group]:
            continue
        kind = GROUP_KIND[group]
        try:
            cls = registry.load(kind, name)  # a clash, a switched-off or broken plugin: its error
        except UnknownPluginError as exc:
            if split_selector(name)[1] or exc.disabled_by:
                raise
            listed = sorted(options[group])
            raise UnknownPluginError(kind, name, listed) from None
        # Selectable but not stored (NAME@DIST spelled another way, or with no clash): store it.
        ConfigStore.instance().store(group=group, name=name, node=cls.config_class(name=name),
                                     package=f"metrics.{name}" if kind == "metric" else None)


def apply_plugin_switches(argv: Sequence[str]) -> None:
    """Add the distributions of a ``plugins.disable=[a,b]`` override in ``argv`` to
    ``$VPCFRAME_DISABLE_PLUGINS`` (so the registry and every job a launcher starts leave them
    out) and refresh the registry. A malformed override is left to Hydra."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    lines = [a for a in argv if a.lstrip("+").startswith("plugins.disable=")]
    if not lines:
        return
    try:
        value = OverridesParser.create().parse_overrides(lines)[-1].value()
    except Exception:
        return
    names = value if isinstance(value, list) else [value]
    current = parse_dist_list(os.environ.get(DISABLE_ENV))
    added = [n for n in parse_dist_list(",".join(str(v) for v in names if v)) if n not in current]
    if added:
        os.environ[DISABLE_ENV] = ",".join(current + added)
    get_registry(refresh=True)


def check_argv(argv: Sequence[str], registry: PluginRegistry | None = None) -> None:
    """:func:`check_overrides` on a ``vpcframe`` command line (``sys.argv[1:]``), unless it
    names another primary config (``--config-path/-cp``, ``--config-name/-cn``); a
    ``--config-dir/-cd`` folder joins the search path."""
    from hydra._internal.utils import get_args_parser

    try:
        args, _ = get_args_parser().parse_known_args(list(argv))
    except SystemExit:
        return
    if any(getattr(args, option, None) for option in _FOREIGN_CONFIG_OPTIONS):
        return
    check_overrides(args.overrides, registry, [args.config_dir] if args.config_dir else [])
