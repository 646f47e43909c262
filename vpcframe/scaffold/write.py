"""Writing a plugin distribution folder (see :mod:`vpcframe.scaffold.templates`)."""

from __future__ import annotations

import re
from pathlib import Path

from vpcframe.plugins.registry import KINDS
from vpcframe.plugins.version import PLUGIN_API_VERSION
from vpcframe.scaffold.templates import INIT, KIND_TEMPLATES, PYPROJECT, README

NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*")


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_") if part)


def parse_kinds(text: str | list[str]) -> list[str]:
    """``"strategy,metric"`` → ``["strategy", "metric"]`` (order kept, repeats dropped).

    Raises:
        ValueError: naming ``--kind``, an unknown kind and the valid ones.
    """
    kinds = list(dict.fromkeys(k.strip() for k in (text.split(",") if isinstance(text, str) else text)
                               if k.strip()))
    bad = [k for k in kinds if k not in KIND_TEMPLATES]
    if bad or not kinds:
        raise ValueError(f"--kind must be one or more of {', '.join(KIND_TEMPLATES)} "
                         f"(comma-separated), got {text!r}")
    return kinds


def new_plugin(name: str, kind: str | list[str], out_dir: Path) -> list[Path]:
    """Write the distribution ``vpcframe-<name>`` with one plugin ``name`` of each kind in
    ``kind`` (``"strategy"``, ``"strategy,metric"`` or a list) into ``out_dir`` (which must not
    exist or be empty): one module and one test file per kind, one pyproject with every entry
    point; return the files written.

    Raises:
        ValueError: a name that is not a lower-case identifier, an unknown kind, or a
            non-empty ``out_dir``.
    """
    if not NAME_PATTERN.fullmatch(name):
        raise ValueError(f"NAME must be a lower-case Python identifier (letters, digits, _), got {name!r}")
    kinds = parse_kinds(kind)
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise ValueError(f"--out {out_dir} exists and is not empty; choose a new folder")
    package = f"vpcframe_{name}"
    suffix = {"strategy": "Strategy", "metric": "Metric", "extractor": "Extractor", "dataset": "Dataset"}
    common = {"name": name, "dist": f"vpcframe-{name.replace('_', '-')}", "package": package,
              "api": PLUGIN_API_VERSION, "folder": str(out_dir), "kinds": " and ".join(kinds)}
    per_kind, files = [], {}
    for k in kinds:
        fields = {**common, "kind": k, "cls": _camel(name) + suffix[k],
                  "config": _camel(name) + suffix[k] + "Config", "group": KINDS[k].entry_point_group,
                  "section": f"metrics.{name}" if k == "metric" else k}
        module, test, usage = KIND_TEMPLATES[k]
        fields["usage"] = usage.format(**fields)
        per_kind.append(fields)
        files[f"src/{package}/{k}.py"] = module.format(**fields)
        files[f"tests/test_{name}_{k}.py"] = test.format(**fields)
    common["entry_points"] = "\n".join(f'[project.entry-points."{f["group"]}"]\n'
                                        f'{name} = "{package}.{f["kind"]}:{f["cls"]}"\n'
                                        for f in per_kind)
    common["usage"] = "; ".join(f"`vpcframe {f['usage']}`" for f in per_kind)
    common["usage_lines"] = "\n".join(f".venv/bin/vpcframe {f['usage']}" for f in per_kind)
    common["layout"] = "\n".join(
        f"- `src/{package}/{f['kind']}.py`: the {f['kind']} `{f['cls']}` and its config dataclass "
        f"(its fields are the `{f['section']}.*` keys; an unknown key fails with the valid ones listed);"
        for f in per_kind)
    files = {"pyproject.toml": PYPROJECT.format(**common), "README.md": README.format(**common),
             f"src/{package}/__init__.py": INIT.format(**common), **files}
    written = []
    for relative, text in files.items():
        path = out_dir / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written
