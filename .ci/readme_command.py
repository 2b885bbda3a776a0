#!/usr/bin/env python3
"""Print the N-th command of the README's first code block (1: the default study, 2: the tests).

``.ci/run`` runs command 2 exactly as a user would copy it; ``tests/test_docs.py``
checks that the block holds exactly those two commands. Standard library only:
it runs before any virtual environment exists.

Usage: ``python3 .ci/readme_command.py N [README]``
"""

from __future__ import annotations

import sys
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def first_block_commands(text: str) -> list[str]:
    """The non-blank lines of the first fenced code block of a markdown text.

    Parameters
    ----------
    text : str
        Markdown.

    Returns
    -------
    list of str
        Each non-blank line between the first pair of ``` fences, stripped.

    Raises
    ------
    ValueError
        When the text has no closed code block.
    """
    lines = text.splitlines()
    fences = [i for i, line in enumerate(lines) if line.lstrip().startswith("```")]
    if len(fences) < 2:
        raise ValueError("no closed code block")
    return [line.strip() for line in lines[fences[0] + 1:fences[1]] if line.strip()]


def main(argv: list[str]) -> int:
    if not argv or not argv[0].isdigit():
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    n = int(argv[0])
    path = Path(argv[1]) if len(argv) > 1 else README
    try:
        commands = first_block_commands(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        print(f"{path}: {err}", file=sys.stderr)
        return 1
    if not 1 <= n <= len(commands):
        print(f"{path}: the first code block has {len(commands)} command(s), not {n}", file=sys.stderr)
        return 1
    print(commands[n - 1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
