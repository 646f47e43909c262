"""The plugin API version (re-exported as ``vpcframe.api.PLUGIN_API_VERSION``).

An integer raised only when the public plugin API (``vpcframe/api.py``) changes in a way that
breaks existing plugins (a removed name, a changed signature or contract); additions keep it.
It lives here, below the registry that enforces it, so no layer imports upward.
"""

PLUGIN_API_VERSION = 1
