"""The ``vpcframe-plugins`` console script: every installed plugin, one line each."""

from __future__ import annotations

import argparse
import sys

from vpcframe.plugins.registry import KINDS, PluginInfo, get_registry


def format_plugin_line(info: PluginInfo, widths: tuple[int, int, int]) -> str:
    status = "ok" if info.ok else f"broken: {info.error}"
    kind_w, name_w, dist_w = widths
    return f"{info.kind:<{kind_w}}  {info.name:<{name_w}}  {info.distribution:<{dist_w}}  {status}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="vpcframe-plugins",
        description="List the installed vpcframe plugins: kind, name, distribution==version, "
                    "ok or broken (with the reason).",
    )
    parser.add_argument("--kind", choices=sorted(KINDS), help="only this kind of plugin")
    args = parser.parse_args(argv)
    infos = [i for i in get_registry().describe() if args.kind is None or i.kind == args.kind]
    if not infos:
        print("no plugins installed")
        return 0
    widths = (max(len(i.kind) for i in infos), max(len(i.name) for i in infos),
              max(len(i.distribution) for i in infos))
    for info in infos:
        print(format_plugin_line(info, widths))
    # A broken plugin is worth a non-zero exit for scripts and CI; the listing is still complete.
    return 1 if any(not i.ok for i in infos) else 0


if __name__ == "__main__":
    sys.exit(main())
