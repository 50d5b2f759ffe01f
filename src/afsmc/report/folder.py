"""An output folder as the report reads it: which command wrote it and its files, read with
errors that name the file."""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..outputs import MARKER

#: The commands whose folders a report reads.
KINDS = ("paper", "simulate", "compare", "campaign", "tune")


@dataclass(frozen=True)
class Folder:
    path: Path
    kind: str

    def has(self, name: str) -> bool:
        return (self.path / name).is_file()

    def json(self, name: str, required: bool = True):
        """A JSON file of the folder (None when absent and not ``required``)."""
        path = self.path / name
        if not path.is_file():
            if required:
                raise InputError(str(path), "", f"the file an 'afsmc {self.kind}' folder holds",
                                 "no such file (an unfinished or older output?)")
            return None
        try:
            return json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise InputError(str(path), "", "a JSON file written by afsmc",
                             f"{type(exc).__name__}: {exc}") from None

    def csv_rows(self, name: str, columns: dict[str, str] | None = None
                 ) -> list[dict[str, object]]:
        """The rows of a CSV file of the folder; ``columns`` (name: ``"text"``,
        ``"number"`` (an empty cell is None) or ``"int"``): the columns it must have, each
        cell parsed (an InputError names the file, the column, the line, what was expected
        and found)."""
        path = self.path / name
        try:
            with path.open(newline="") as fh:
                reader = csv.DictReader(fh)
                rows = list(reader)
                header = reader.fieldnames or []
        except OSError as exc:
            raise InputError(str(path), "", f"the file an 'afsmc {self.kind}' folder holds",
                             exc.strerror or type(exc).__name__) from None
        except (csv.Error, UnicodeDecodeError) as exc:
            raise InputError(str(path), "", f"a CSV file written by afsmc {self.kind}",
                             f"{type(exc).__name__}: {exc}") from None
        if columns is None:
            return rows
        for col in columns:
            if col not in header:
                raise InputError(str(path), col, f"a column '{col}' (the header of a file "
                                 f"written by afsmc {self.kind}: {', '.join(columns)})",
                                 f"a header without it: {', '.join(header) or 'none'}")
        out = []
        for line, row in enumerate(rows, start=2):
            if None in row or any(row[c] is None for c in columns):
                raise InputError(str(path), "", f"{len(header)} cells on every line (as in "
                                 "the header)", f"line {line} with another number of cells")
            parsed = dict(row)
            for col, kind in columns.items():
                parsed[col] = _cell(row[col], kind, str(path), col, line)
            out.append(parsed)
        return out


def _cell(value: str, kind: str, source: str, col: str, line: int):
    """A CSV cell as ``kind`` (text, number: float or None for empty, int)."""
    if kind == "text":
        return value
    try:
        if kind == "int":
            return int(value)
        if value == "":
            return None
        number = float(value)
    except ValueError:
        expected = "an integer" if kind == "int" else "a number (or an empty cell)"
        raise InputError(source, col, expected, f"{value!r} on line {line}") from None
    if not math.isfinite(number):
        raise InputError(source, col, "a finite number (or an empty cell)",
                         f"{value!r} on line {line}")
    return number


#: Field kinds of :func:`check_fields`.
_KINDS = {"text": (str,), "number": (int, float), "int": (int,), "list": (list,),
          "table": (dict,)}


def check_fields(doc, source: str, fields: dict[str, str], where: str = "") -> None:
    """Refuse a JSON document (``source``) of which a key of ``fields`` (dotted: "a.b") is
    missing or not of its kind (``"text"``, ``"number"``, ``"int"``, ``"list"``, ``"table"``;
    ``"number?"``: a number or null; a digit is an item of a list: "window.0"), naming the
    file, the key, expected and found.

    Parameters
    ----------
    doc : object
        The parsed JSON document.
    source : str
        Its file, for the message.
    fields : dict
        Dotted key -> kind.
    where : str
        A key prefix for the message ("" for the document itself).

    Raises
    ------
    InputError
        For the first key missing or of another kind.
    """
    for key, kind in fields.items():
        node, parts = doc, key.split(".")
        for i, part in enumerate(parts):
            here = ".".join(filter(None, [where, *parts[:i + 1]]))
            if isinstance(node, list) and part.isdigit():
                if int(part) >= len(node):
                    raise InputError(source, ".".join(filter(None, [where, *parts[:i]])),
                                     f"a list of at least {int(part) + 1} items",
                                     _kind(node))
                node = node[int(part)]
                continue
            if not isinstance(node, dict):
                raise InputError(source, ".".join(filter(None, [where, *parts[:i]])) or
                                 "<document>", "a table (JSON object)", _kind(node))
            if part not in node:
                raise InputError(source, here, f"a key '{part}' ({kind.rstrip('?')}, as "
                                 "afsmc writes it)", "no such key")
            node = node[part]
        optional = kind.endswith("?")
        types = _KINDS[kind.rstrip("?")]
        ok = (node is None and optional) or (isinstance(node, types)
                                             and not isinstance(node, bool))
        if ok and kind.rstrip("?") == "number" and node is not None:
            ok = math.isfinite(node)
        if not ok:
            raise InputError(source, ".".join(filter(None, [where, key])),
                             {"text": "a string", "number": "a finite number", "int":
                              "an integer", "list": "a list", "table": "a table (JSON "
                              "object)"}[kind.rstrip("?")] + (" or null" if optional else ""),
                             _kind(node))


def _kind(value) -> str:
    text = json.dumps(value)
    return f"{type(value).__name__ if value is not None else 'null'} {text[:60]}"


def open_folder(path, kind: str | None = None) -> Folder:
    """The folder and the command that wrote it (``kind``, else its marker file; a tuning
    folder by its ``tuning.json``), or an InputError saying what it is not."""
    path = Path(path)
    if not path.is_dir():
        raise InputError(str(path), "", "an output folder of afsmc (" + ", ".join(KINDS) + ")",
                         "an existing file" if path.exists() else "no such folder")
    try:
        kind = kind or json.loads((path / MARKER).read_text()).get("command")
    except (OSError, ValueError, AttributeError):
        pass
    kind = kind.split()[0] if isinstance(kind, str) and kind else None  # "campaign run"
    if kind is None and (path / "tuning.json").is_file():
        kind = "tune"
    if kind not in KINDS:
        found = f"the output of 'afsmc {kind}'" if kind else \
            "a folder without afsmc's marker file (" + MARKER + ") or tuning.json"
        raise InputError(str(path), "", "an output folder of afsmc " + ", ".join(KINDS),
                         found)
    return Folder(path, kind)
