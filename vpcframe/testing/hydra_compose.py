"""The config half of the contract: a plugin's config dataclass composes in Hydra, takes the
given parameters from the command line and refuses keys it does not have."""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from vpcframe.plugins.registry import KINDS, to_plugin_config

#: A key no plugin config has.
BOGUS_KEY = "not_a_parameter_of_this_plugin"


def _override_value(value: Any) -> str:
    """``value`` in Hydra's override grammar (lists, numbers, booleans, null, quoted strings)."""
    if isinstance(value, str):
        return "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"
    return json.dumps(value)


def check_config(cls: type, name: str, params: dict[str, Any]) -> Any:
    """Compose ``cls.config_class`` in Hydra with ``params`` as command-line overrides, convert
    it with the registry's converter and return the config; assert that each parameter arrives
    with its value and that Hydra refuses an unknown key (``<group>.<key>=1``).

    Raises:
        AssertionError: naming the plugin and what broke.
        ValueError: a parameter the plugin itself rejects (its own message).
    """
    from hydra import compose, initialize
    from hydra.core.config_store import ConfigStore
    from hydra.errors import ConfigCompositionException

    kind = getattr(cls, "kind", None)
    assert kind in KINDS, f"{cls.__qualname__}.kind must be one of {', '.join(KINDS)}, got {kind!r}"
    config_class = cls.config_class
    assert dataclasses.is_dataclass(config_class), f"{cls.__qualname__}.config_class is not a dataclass"
    fields = {f.name for f in dataclasses.fields(config_class)}
    unknown = sorted(set(params) - fields)
    assert not unknown, (f"{cls.__qualname__}: {unknown} are not fields of "
                         f"{config_class.__name__} ({', '.join(sorted(fields))})")
    group = "plugin"
    store_name = f"vpcframe_testing_{kind}_{name}"
    ConfigStore.instance().store(name=store_name, node={group: config_class(name=name)})
    overrides = [f"{group}.{key}={_override_value(value)}" for key, value in params.items()]
    with initialize(version_base="1.3", config_path=None):
        cfg = compose(config_name=store_name, overrides=overrides)
        try:
            compose(config_name=store_name, overrides=[f"{group}.{BOGUS_KEY}=1"])
        except ConfigCompositionException:
            pass
        else:
            raise AssertionError(f"{cls.__qualname__}: Hydra accepted the unknown key "
                                 f"{group}.{BOGUS_KEY}: is {config_class.__name__} a dataclass?")
    config = to_plugin_config(cls, cfg[group], prefix=KINDS[kind].config_group)
    assert isinstance(config, config_class), f"{cls.__qualname__}: converted to {type(config)}"
    for key, value in params.items():
        got = getattr(config, key)
        if isinstance(got, (list, tuple)):
            got = list(got)
        expected = list(value) if isinstance(value, (list, tuple)) else value
        assert got == expected, f"{cls.__qualname__}: {key}={value!r} composed to {got!r}"
    return config
