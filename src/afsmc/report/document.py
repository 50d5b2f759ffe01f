"""The parts a report page is made of, and the page itself (one self-contained HTML file).

A section holds blocks: paragraphs, tables, figures, verdict lists. Numbers enter a table as
:func:`num` cells: the text shown (:func:`afsmc.outputs.short_number`, 4 significant digits),
the exact value (``data-value``, ``repr``) and, for a number read from a data file, where it
came from (``data-ref``, e.g. ``summary.csv:afsmc/median/IAE/value``), so that a test (or a
reviewer) can check any number of the page against the files. Figures are inlined as data
URIs; the page loads nothing from anywhere (no scripts, no external styles, fonts or images).
"""
from __future__ import annotations

import base64
import math
import numbers
from dataclasses import dataclass, field
from pathlib import Path

from ..outputs import short_number


@dataclass(frozen=True)
class Cell:
    """A table cell: ``text`` shown; ``value`` the exact number behind it (None: text only);
    ``ref`` the file and key it was read from; ``cls`` a CSS class (pass, fail, ...)."""

    text: str
    value: float | int | None = None
    ref: str | None = None
    cls: str = ""

    @property
    def data_value(self) -> str | None:
        if self.value is None:
            return None
        if isinstance(self.value, int):
            return str(self.value)
        return repr(float(self.value)) if math.isfinite(self.value) else str(self.value)


def shown(value) -> str:
    """How a number is shown: an integer (a count, a seed) in full, anything else to 4
    significant digits ("n/a" for None or non-finite)."""
    if isinstance(value, numbers.Integral):
        return str(int(value))
    return short_number(None if value is None else float(value))


def num(value, ref: str | None = None, cls: str = "") -> Cell:
    """A number cell ("n/a" for None or a non-finite value)."""
    if value is None or isinstance(value, bool):
        return Cell("n/a" if value is None else str(value), None, ref, cls)
    exact = int(value) if isinstance(value, numbers.Integral) else float(value)
    return Cell(shown(value), exact, ref, cls)


def text(value, cls: str = "") -> Cell:
    return Cell("" if value is None else str(value), None, None, cls)


def verdict(passed: bool | None) -> Cell:
    if passed is None:
        return Cell("n/a", cls="na")
    return Cell("pass" if passed else "FAIL", cls="pass" if passed else "fail")


@dataclass(frozen=True)
class Table:
    columns: tuple[str, ...]
    rows: tuple[tuple[Cell, ...], ...]
    caption: str = ""
    source: str = ""            # the data file the numbers come from
    kind: str = "table"


@dataclass(frozen=True)
class Figure:
    data_uri: str
    caption: str
    source: str = ""            # the figure file of the folder, or "" when drawn here
    kind: str = "figure"


@dataclass(frozen=True)
class Para:
    text: str
    cls: str = ""
    kind: str = "para"


@dataclass(frozen=True)
class Pre:
    """A text file of the folder shown as it is (e.g. best.toml)."""
    text: str
    source: str
    kind: str = "pre"


@dataclass(frozen=True)
class Items:
    items: tuple[str, ...]
    kind: str = "items"


@dataclass
class Section:
    title: str
    anchor: str
    blocks: list = field(default_factory=list)

    def add(self, *blocks) -> "Section":
        self.blocks.extend(b for b in blocks if b is not None)
        return self


def table(columns, rows, caption: str = "", source: str = "") -> Table:
    """A table; plain strings and numbers in ``rows`` become cells."""
    def cell(v):
        if isinstance(v, Cell):
            return v
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return num(v)
        return text(v)
    return Table(tuple(columns), tuple(tuple(cell(v) for v in r) for r in rows), caption,
                 source)


def png_figure(path: Path, caption: str) -> Figure | None:
    """A PNG file of the folder, inlined (None when the folder does not hold it)."""
    try:
        data = Path(path).read_bytes()
    except OSError:
        return None
    return Figure(png_uri(data), caption, Path(path).name)


def png_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def figure_uri(fig) -> str:
    """A matplotlib figure as an inlined PNG (closed afterwards)."""
    import io

    import matplotlib.pyplot as plt
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return png_uri(buf.getvalue())
