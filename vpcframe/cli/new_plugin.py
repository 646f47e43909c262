"""``vpcframe new-plugin NAME --kind KIND[,KIND...]`` (also ``vpcframe-new-plugin``): write a
working plugin distribution (pyproject with an entry point per kind, each plugin with its config
dataclass, contract tests, README) to start from."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from vpcframe.scaffold.templates import KIND_TEMPLATES
from vpcframe.scaffold.write import new_plugin


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="vpcframe new-plugin",
        description="Write a new vpcframe plugin distribution vpcframe-NAME: pyproject.toml with "
                    "an entry point per kind, src/vpcframe_NAME/<kind>.py for each, tests/ "
                    "(vpcframe.testing), README.",
    )
    parser.add_argument("name", metavar="NAME", help="entry-point name, e.g. route_sectors")
    parser.add_argument("--kind", required=True, metavar="KIND[,KIND...]",
                        help=f"plugin kind(s), comma-separated: {', '.join(KIND_TEMPLATES)} "
                             "(e.g. strategy,metric: one package with both)")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="folder to create (default: ./vpcframe-NAME)")
    args = parser.parse_args(argv)
    out = args.out or Path(f"vpcframe-{args.name.replace('_', '-')}")
    try:
        files = new_plugin(args.name, args.kind, out)
    except ValueError as exc:
        parser.error(str(exc))
    print(f"wrote {len(files)} files to {out}:")
    for path in files:
        print(f"  {path}")
    python = sys.executable  # vpcframe's own interpreter: install where vpcframe can find it
    print(f"next: {python} -m pip install -e {out} && {python} -m pytest {out}/tests")
    return 0


if __name__ == "__main__":
    sys.exit(main())
