"""House rule: small modules with one job each, none over 400 lines."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MAX_LINES = 400
#: Modules allowed over the limit for now, with why. Issue 15 splits data/synthetic/world.py on
#: another branch (H3); the lead removes this entry after merging it (the test fails until then
#: once the split lands: a stale entry is an error too).
OVER_THE_LIMIT: dict[str, str] = {
    "vpcframe/data/synthetic/world.py": "split by issue 15 (H3), remove after the merge",
}


def line_counts() -> dict[str, int]:
    return {p.relative_to(REPO).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
            for p in sorted((REPO / "vpcframe").rglob("*.py"))}


def test_no_module_is_over_400_lines():
    counts = line_counts()
    too_long = {path: n for path, n in counts.items() if n > MAX_LINES and path not in OVER_THE_LIMIT}
    assert not too_long, f"modules over {MAX_LINES} lines (split them, one job each): {too_long}"


def test_the_allow_list_is_not_stale():
    counts = line_counts()
    stale = [path for path in OVER_THE_LIMIT if counts.get(path, 0) <= MAX_LINES]
    assert not stale, f"remove from OVER_THE_LIMIT in {Path(__file__).name} (now within {MAX_LINES} lines "\
                      f"or gone): {stale}"
