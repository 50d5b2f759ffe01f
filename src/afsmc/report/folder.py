"""An output folder as the report reads it: which command wrote it and its files, read with
errors that name the file."""
from __future__ import annotations

import csv
import json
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

    def csv_rows(self, name: str) -> list[dict[str, str]]:
        path = self.path / name
        try:
            with path.open(newline="") as fh:
                return list(csv.DictReader(fh))
        except OSError as exc:
            raise InputError(str(path), "", f"the file an 'afsmc {self.kind}' folder holds",
                             exc.strerror or type(exc).__name__) from None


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
