"""The ``vpcframe-plugins`` console script: every registration of every plugin, one line each
(kind, name, ``dist==version``, status), then one message per name clash with the overrides
that pick each side."""

from __future__ import annotations

import argparse
import sys

from vpcframe.plugins.errors import selector
from vpcframe.plugins.registry import KINDS, PluginClashError, PluginInfo, get_registry
from vpcframe.plugins.switches import DISABLE_ENV


def plugin_status(info: PluginInfo) -> str:
    """``ok``, ``broken: <reason>``, ``disabled (...)`` or ``clash: select with ...``."""
    if info.disabled:
        return f"disabled ({DISABLE_ENV} / plugins.disable)"
    status = "ok" if info.ok else f"broken: {info.error}"
    if info.clash:
        status += f"; name clash: select with {selector(info.kind, info.clash)}"
    return status


def format_plugin_line(info: PluginInfo, widths: tuple[int, int, int]) -> str:
    kind_w, name_w, dist_w = widths
    return (f"{info.kind:<{kind_w}}  {info.name:<{name_w}}  {info.distribution:<{dist_w}}  "
            f"{plugin_status(info)}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="vpcframe-plugins",
        description="List every registered vpcframe plugin: kind, name, distribution==version, "
                    "ok / broken (with the reason) / disabled / name clash (with the override "
                    f"that selects it). {DISABLE_ENV}=dist1,dist2 switches distributions off.",
    )
    parser.add_argument("--kind", choices=sorted(KINDS), help="only this kind of plugin")
    args = parser.parse_args(argv)
    registry = get_registry()
    infos = [i for i in registry.describe() if args.kind is None or i.kind == args.kind]
    if not infos:
        print("no plugins installed")
        return 0
    widths = (max(len(i.kind) for i in infos), max(len(i.name) for i in infos),
              max(len(i.distribution) for i in infos))
    for info in infos:
        print(format_plugin_line(info, widths))
    for kind in [args.kind] if args.kind else list(KINDS):
        for name, sides in registry.clashes(kind).items():
            print(f"\n{PluginClashError(kind, name, sides)}")
    # A broken plugin is worth a non-zero exit for scripts and CI; the listing is still complete.
    return 1 if any(not i.ok for i in infos) else 0


if __name__ == "__main__":
    sys.exit(main())
