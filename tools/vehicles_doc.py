"""Write docs/vehicles.md from the shipped parameter sets (afsmc.analysis.vehicles).

Usage: python tools/vehicles_doc.py [--check]   (--check: exit 1 if the file is out of date)
"""
from __future__ import annotations

import sys
from pathlib import Path

from afsmc.analysis.vehicles import vehicles_markdown

DOC = Path(__file__).resolve().parents[1] / "docs" / "vehicles.md"


def main(argv: list[str]) -> int:
    """Write (or with ``--check`` compare) docs/vehicles.md; returns the exit status.

    Parameters
    ----------
    argv : list of str
        The arguments (``--check`` or nothing).

    Returns
    -------
    int
        0 written or up to date, 1 out of date (``--check``).
    """
    text = vehicles_markdown()
    if "--check" in argv:
        same = DOC.exists() and DOC.read_text(encoding="utf-8") == text
        print("docs/vehicles.md is " + ("up to date" if same else "out of date"))
        return 0 if same else 1
    DOC.write_text(text, encoding="utf-8")
    print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
