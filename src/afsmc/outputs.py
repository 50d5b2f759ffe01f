"""Output folders that are complete or absent, and output files that strict parsers accept.

Every command that writes a folder (``afsmc simulate``, ``afsmc paper``, and the commands built
on them) writes through :func:`output_folder`:

1. Before any work, the target is checked: ``--out`` must be a new folder, an empty one, or a
   previous output of the *same* command (recognised by its ``.afsmc-output.json`` marker);
   any other existing folder is refused unless ``overwrite`` is given (it is then replaced,
   with everything in it). A file, an unwritable location, the current folder (or one of its
   parents) and a disk with less free space than the output needs are refused too.
2. The files are written into a hidden temporary folder beside ``--out``.
3. Only when everything is written is that folder renamed into place (the previous output, if
   any, is moved aside first and then deleted). An error, Ctrl-C or a full disk removes the
   temporary folder; a SIGKILL leaves it beside ``--out`` (hidden, named ``.NAME.partial-*``),
   never mixed into ``--out``.

JSON is written with :func:`write_json`: non-finite numbers become ``null`` (the data say why,
e.g. a status), so the files parse with any strict JSON parser.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from . import __version__
from .errors import InputError

MARKER = ".afsmc-output.json"
#: Free space asked for beyond a command's own estimate (bytes).
SPACE_MARGIN = 1 * 2**20


def json_safe(obj):
    """``obj`` with every non-finite float replaced by None (recursively through dicts,
    lists and tuples); numpy scalars become Python numbers."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):   # numpy scalar
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps_json(obj) -> str:
    """Strict JSON text (no NaN / Infinity tokens) of ``obj``, see :func:`json_safe`."""
    return json.dumps(json_safe(obj), indent=2, allow_nan=False)


def write_json(path: Path, obj) -> Path:
    path.write_text(dumps_json(obj) + "\n")
    return path


def format_number(x: float) -> str:
    """A CSV cell: 12 significant digits, exact for what they show, never ``inf`` for a
    finite number; non-finite values are an empty cell."""
    return f"{x + 0.0:.12g}" if math.isfinite(x) else ""    # + 0.0: no "-0"


def _marker_command(folder: Path) -> str | None:
    try:
        return str(json.loads((folder / MARKER).read_text())["command"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def check_target(out: Path, command: str, overwrite: bool, need_bytes: int = 0) -> Path:
    """Refuse an ``--out`` that cannot receive this command's output (module docstring);
    returns the resolved target. Creates missing parent folders."""
    key = ""
    opt = f"--out {out}"
    target = Path(os.path.abspath(out))
    cwd = Path.cwd().resolve()
    if target == cwd or target in cwd.parents or target == Path(target.anchor):
        raise InputError(opt, key, "a folder other than the current one or its parents",
                         "the current folder" if target == cwd else "a parent of it")
    if target.exists() and not target.is_dir():
        raise InputError(opt, key, f"a folder (new, or a previous output of afsmc "
                         f"{command})", "an existing file")
    if target.is_dir() and any(target.iterdir()):
        previous = _marker_command(target)
        if previous != command and not overwrite:
            found = (f"the output of 'afsmc {previous}'" if previous
                     else "a non-empty folder that afsmc did not write")
            raise InputError(opt, key, f"a new or empty folder, or a previous output of "
                             f"'afsmc {command}' (or pass --overwrite to replace it and all it "
                             "holds)", found)
    parent = target.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=parent).close()
    except OSError as exc:
        raise InputError(opt, key, "a location where a folder can be written",
                         f"{parent}: {exc.strerror or type(exc).__name__}") from None
    free = shutil.disk_usage(parent).free
    if free < need_bytes + SPACE_MARGIN:
        raise InputError(opt, key, f"at least {(need_bytes + SPACE_MARGIN) / 2**20:.1f} "
                         f"MiB free on its disk", f"{free / 2**20:.1f} MiB free")
    return target


@contextmanager
def output_folder(out: Path, command: str, overwrite: bool = False,
                  need_bytes: int = 0) -> Iterator[Path]:
    """Check ``out`` now, yield a temporary folder to write into, and move it into place when
    the block completes (see the module docstring). On any exception nothing is changed."""
    target = check_target(Path(out), command, overwrite, need_bytes)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    try:
        yield tmp
        write_json(tmp / MARKER, {"command": command, "afsmc": __version__,
                                  "written": time.strftime("%Y-%m-%dT%H:%M:%S%z")})
        _move_into_place(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _move_into_place(tmp: Path, target: Path) -> None:
    old = None
    if target.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
        os.replace(target, old / target.name)
    try:
        os.replace(tmp, target)
    except OSError:
        if old is not None:                         # put the previous output back
            os.replace(old / target.name, target)
        raise
    finally:
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
