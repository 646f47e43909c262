"""Deprecated alias of :mod:`vpcframe.config.plugin_overrides` (see :mod:`vpcframe.plugins.deprecated`)."""

from vpcframe.plugins.deprecated import alias_module

alias_module("vpcframe.config.check", "vpcframe.config.plugin_overrides", "vpcframe.config.plugin_overrides")
