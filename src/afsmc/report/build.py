"""``afsmc report DIR``: one self-contained HTML page from an output folder."""
from __future__ import annotations

import importlib
import time
from pathlib import Path

from .. import __version__
from ..errors import InputError, parse_toml, read_text_file
from ..outputs import atomic_write_bytes
from .folder import open_folder

REPORT = "report.html"


#: The page builder of each folder kind: (module of this package, function). Only the one a
#: folder needs is imported (the campaign page brings pyarrow and scipy.stats, which a paper
#: report does not use: 0.5-0.7 s of a warm ``afsmc paper``).
PAGES = {"paper": ("runs", "paper_page"), "simulate": ("runs", "simulate_page"),
         "compare": ("runs", "compare_page"), "campaign": ("campaign_page", "campaign_page"),
         "tune": ("tuning_page", "tune_page")}


def page_builder(kind: str):
    """The function that builds the page of a folder of ``kind`` (a key of PAGES)."""
    module, name = PAGES[kind]
    return getattr(importlib.import_module(f"{__package__}.{module}"), name)


def load_requirements_file(path) -> tuple[dict, str]:
    """The ``[requirements]`` table of a TOML file (a scenario, a campaign, or a file with
    only that table), and the file's name for messages."""
    text = read_text_file(Path(path))
    doc = parse_toml(text, str(path))
    if "requirements" not in doc:
        raise InputError(str(path), "requirements", "a [requirements] table "
                         "(docs/report.md)", "a file without one")
    return doc["requirements"], str(path)


def render(title: str, sections, folder: Path) -> str:
    import jinja2
    env = jinja2.Environment(loader=jinja2.PackageLoader("afsmc.report", "templates"),
                             autoescape=True, undefined=jinja2.StrictUndefined,
                             trim_blocks=True, lstrip_blocks=True)
    return env.get_template("report.html.j2").render(
        title=title, subtitle=f"Evidence report of the folder {folder}",
        sections=[s for s in sections if s.blocks], version=__version__, folder=str(folder),
        written=time.strftime("%Y-%m-%d %H:%M:%S %Z"))


def write_report(folder, requirements: tuple[dict, str] | None = None,
                 resimulate: bool = True, kind: str | None = None,
                 shown_as: Path | None = None) -> Path:
    """Write ``folder/report.html`` from the folder's files (written to a temporary name and
    renamed: never half-written). ``requirements``: a ``[requirements]`` table and its
    source, used instead of the folder's own; ``resimulate``: a campaign's worst and median
    cases are flown again and plotted (off: the page says so); ``kind``: the command that
    wrote the folder, when its marker is not written yet (``afsmc paper`` writes its report
    before the folder is moved into place) and ``shown_as`` the folder's name on the page
    then (its final place, not the temporary one).

    Parameters
    ----------
    folder : str or Path
        An output folder of ``paper``, ``simulate``, ``compare``, ``campaign`` or ``tune``.
    requirements : tuple of (dict, str), optional
        A ``[requirements]`` table and its source, instead of the folder's own (not for a
        ``paper`` folder).
    resimulate : bool
        Fly a campaign's worst and median cases again and plot them.
    kind : str, optional
        The command that wrote the folder, when its marker is not written yet.
    shown_as : Path, optional
        The folder's name on the page; default ``folder``.

    Returns
    -------
    Path
        ``folder/report.html``.

    Raises
    ------
    InputError
        For a folder no command of afsmc wrote, or requirements for a paper folder.
    """
    f = open_folder(folder, kind)
    if requirements is not None and f.kind == "paper":
        raise InputError("--requirements", "", "a folder of simulate, compare or campaign (the "
                         "paper's folder is checked against the paper)", "a paper folder")
    page = page_builder(f.kind)
    kwargs = {"requirements": requirements}
    if f.kind == "campaign":
        kwargs["resimulate"] = resimulate
    title, sections = page(f, **kwargs)
    html = render(title, sections, Path(shown_as) if shown_as is not None else f.path)
    target = f.path / REPORT
    atomic_write_bytes(target, html.encode("utf-8"))
    return target
