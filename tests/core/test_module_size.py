"""House rule: small modules with one job each, none over 400 lines."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MAX_LINES = 400


def line_counts() -> dict[str, int]:
    return {p.relative_to(REPO).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
            for p in sorted((REPO / "vpcframe").rglob("*.py"))}


def test_no_module_is_over_400_lines():
    counts = line_counts()
    assert counts, "no modules found under vpcframe/"
    too_long = {path: n for path, n in counts.items() if n > MAX_LINES}
    assert not too_long, f"modules over {MAX_LINES} lines (split them, one job each): {too_long}"
