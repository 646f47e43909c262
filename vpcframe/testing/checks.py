"""Deprecated alias of :mod:`vpcframe.testing.contract_checks` (see :mod:`vpcframe.plugins.deprecated`)."""

from vpcframe.plugins.deprecated import alias_module

alias_module("vpcframe.testing.checks", "vpcframe.testing.contract_checks", "vpcframe.testing")
