"""The example scenarios shipped in the package (no heavy imports: ``afsmc scenarios`` lists
them at once)."""
from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..errors import InputError


def shipped_scenarios() -> list[str]:
    """Names of the example scenarios shipped in the package.

    Returns
    -------
    list of str
        The names (file names without ``.toml``) of the package's ``scenarios`` folder,
        sorted; each is accepted wherever a scenario file is (:func:`scenario_path`).
    """
    folder = resources.files("afsmc") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """A shipped scenario by name, or a file path."""
    name = str(name_or_path)
    if name in shipped_scenarios():
        return Path(str(resources.files("afsmc") / "scenarios" / f"{name}.toml"))
    path = Path(name)
    if not path.exists():
        raise InputError(name, "<file>", "an existing scenario TOML file or a shipped scenario "
                         f"({', '.join(shipped_scenarios())})", "no such file")
    return path
