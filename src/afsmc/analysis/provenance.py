"""``manifest.json`` of a ``simulate``, ``compare`` or ``paper`` folder: what produced it.

The afsmc and library versions, the command line, the time, and per scenario its name,
source, seed, the validated document (every default filled in, gains overlays applied) and the
sha256 of that document, so that a report can say exactly what was flown and a reader can
check that two folders flew the same thing. (A campaign folder has its own manifest, with the
campaign's fingerprint: :mod:`afsmc.campaign.store`.)
"""
from __future__ import annotations

import hashlib
import json
import time

from .. import __version__
from ..outputs import command_line, json_safe, library_versions
from ..scenario import Scenario

FORMAT = "afsmc-run-manifest-1"


def spec_document(scenario: Scenario) -> dict:
    """The validated scenario as plain JSON values (non-finite numbers as None).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    dict
        Its validated document, every default filled in.
    """
    return json_safe(scenario.spec.model_dump(mode="json"))


def spec_hash(scenario: Scenario) -> str:
    """sha256 of the validated scenario document (keys sorted).

    Parameters
    ----------
    scenario : Scenario
        The scenario.

    Returns
    -------
    str
        The hex digest of :func:`spec_document` as JSON with sorted keys.
    """
    text = json.dumps(spec_document(scenario), sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def run_manifest(command: str, scenarios: list[tuple[str, Scenario]]) -> dict:
    """The manifest of one command's folder; ``scenarios``: (label, scenario) pairs.

    Parameters
    ----------
    command : str
        The command that wrote the folder (``"simulate"``, ``"compare"``, ``"paper"``).
    scenarios : list of (str, Scenario)
        Label and scenario of each run.

    Returns
    -------
    dict
        The format, the command and its command line, the afsmc and library versions, the
        time written and per scenario its label, name, source, seed, document and sha256.
    """
    return {"format": FORMAT, "command": command, "command_line": command_line(),
            "afsmc": __version__, "libraries": library_versions(),
            "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "scenarios": [{"label": label, "name": s.spec.name, "source": s.source,
                           "seed": s.spec.seed, "spec_sha256": spec_hash(s),
                           "spec": spec_document(s)} for label, s in scenarios]}
