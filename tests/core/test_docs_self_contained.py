"""The repository stands alone: its docs and docstrings cite files a user has."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: Files outside the repository that earlier drafts cited.
FOREIGN = re.compile(r"\bSPEC\.md\b|\bNOTES\.md\b|\.\./shared/")


def _project_files() -> list[Path]:
    files = [ROOT / "README.md", ROOT / "BENCHMARKS.md"]
    for folder, pattern in (("vpcframe", "*.py"), ("docs", "*.md"), ("bench", "*"), ("conf", "*.yaml"),
                            ("plugins", "*.py"), ("plugins", "*.md"), ("tests", "*.py")):
        files += [p for p in (ROOT / folder).rglob(pattern) if p.is_file()]
    return [p for p in files if p.exists() and p.resolve() != Path(__file__).resolve()]


def test_no_doc_or_docstring_cites_a_file_outside_the_repository():
    offenders = []
    for path in _project_files():
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if FOREIGN.search(line):
                offenders.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not offenders, "cites a file outside the repository:\n" + "\n".join(offenders)


def test_method_doc_covers_what_the_code_points_at():
    method = (ROOT / "docs" / "METHOD.md").read_text()
    for heading in ("Ground truth of a test image", "Partitioning strategies", "Metrics",
                    "The NCLT layout"):
        assert heading in method
    cited = {m for p in _project_files() if p.suffix == ".py"
             for m in re.findall(r"docs/METHOD\.md,? section (\d)", p.read_text(encoding="utf-8"))}
    sections = set(re.findall(r"^## (\d)\. ", method, flags=re.M))
    assert cited and cited <= sections, f"sections cited {sorted(cited)}, present {sorted(sections)}"
