"""Writing a plugin distribution folder (see :mod:`vpcframe.scaffold.templates`)."""

from __future__ import annotations

import re
from pathlib import Path

from vpcframe.api import PLUGIN_API_VERSION
from vpcframe.plugins.registry import KINDS
from vpcframe.scaffold.templates import INIT, KIND_TEMPLATES, PYPROJECT, README

NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*")


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_") if part)


def new_plugin(name: str, kind: str, out_dir: Path) -> list[Path]:
    """Write the distribution ``vpcframe-<name>`` with one ``kind`` plugin ``name`` into
    ``out_dir`` (which must not exist or be empty); return the files written.

    Raises:
        ValueError: a name that is not a lower-case identifier, an unknown kind, or a
            non-empty ``out_dir``.
    """
    if not NAME_PATTERN.fullmatch(name):
        raise ValueError(f"NAME must be a lower-case Python identifier (letters, digits, _), got {name!r}")
    if kind not in KIND_TEMPLATES:
        raise ValueError(f"--kind must be one of {', '.join(KIND_TEMPLATES)}, got {kind!r}")
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise ValueError(f"--out {out_dir} exists and is not empty; choose a new folder")
    package = f"vpcframe_{name}"
    suffix = {"strategy": "Strategy", "metric": "Metric", "extractor": "Extractor", "dataset": "Dataset"}
    fields = {
        "name": name, "dist": f"vpcframe-{name.replace('_', '-')}", "package": package,
        "cls": _camel(name) + suffix[kind], "config": _camel(name) + "Config", "kind": kind,
        "group": KINDS[kind].entry_point_group, "api": PLUGIN_API_VERSION, "folder": str(out_dir),
        "section": f"metrics.{name}" if kind == "metric" else kind,
    }
    module, test, usage = KIND_TEMPLATES[kind]
    fields["usage"] = usage.format(**fields)
    files = {
        "pyproject.toml": PYPROJECT, "README.md": README, f"src/{package}/__init__.py": INIT,
        f"src/{package}/{kind}.py": module, f"tests/test_{name}.py": test,
    }
    written = []
    for relative, template in files.items():
        path = out_dir / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(template.format(**fields), encoding="utf-8")
        written.append(path)
    return written
