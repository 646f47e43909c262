"""Example vpcframe plugins, written against the public API (``vpcframe.api``) only.

Nothing is imported here: each entry point names its own module, so a plugin that fails to
import never takes the others down, and listing plugins stays cheap.
"""
