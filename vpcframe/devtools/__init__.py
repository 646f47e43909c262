"""Tools for contributors (not used by a run): ``python -m vpcframe.devtools.architecture``."""
