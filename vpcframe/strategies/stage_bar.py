"""A small stage-progress bar for the multi-step strategies (silent when not on a terminal)."""

from __future__ import annotations

from contextlib import contextmanager
from typing import Callable, Iterator

from tqdm.auto import tqdm


@contextmanager
def stages(desc: str, names: list[str]) -> Iterator[Callable[[], None]]:
    """Context yielding ``advance()``; the bar shows the name of the stage now running.

    ``names`` are the stage names in order; call ``advance()`` after finishing each one.
    """
    bar = tqdm(total=len(names), desc=desc, disable=None, leave=False)
    position = [0]

    def advance() -> None:
        position[0] += 1
        bar.update(1)
        if position[0] < len(names):
            bar.set_postfix_str(names[position[0]])

    if names:
        bar.set_postfix_str(names[0])
    try:
        yield advance
    finally:
        bar.close()
