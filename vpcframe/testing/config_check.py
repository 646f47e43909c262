"""Deprecated alias of :mod:`vpcframe.testing.hydra_compose` (see :mod:`vpcframe.plugins.deprecated`)."""

from vpcframe.plugins.deprecated import alias_module

alias_module("vpcframe.testing.config_check", "vpcframe.testing.hydra_compose", "vpcframe.testing")
