"""The example campaigns shipped in the package (``afsmc campaign list``)."""
from __future__ import annotations

from importlib import resources
from pathlib import Path


def shipped_campaigns() -> list[str]:
    """Names of the shipped campaign files."""
    folder = resources.files("afsmc") / "campaigns"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def shipped_path(name: str) -> Path:
    return Path(str(resources.files("afsmc") / "campaigns" / f"{name}.toml"))
