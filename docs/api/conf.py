"""Sphinx configuration of afsmc's API reference (numpydoc docstrings, autodoc).

Build: ``sphinx-build -W --keep-going -b html docs/api docs/api/_build/html`` (the ``docs``
extra: ``pip install '.[docs]'``). The reference is read from the source tree.
"""
import os
import re
import sys

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "src")))

import afsmc  # noqa: E402

project = "afsmc"
author = "afsmc contributors"
release = version = afsmc.__version__

extensions = ["sphinx.ext.autodoc", "numpydoc"]

exclude_patterns = ["_build"]
root_doc = "index"

autodoc_default_options = {"members": True, "member-order": "bysource",
                           "special-members": "__call__",
                           # pydantic's own attributes of the spec models
                           "exclude-members": "model_config, model_fields, "
                                              "model_computed_fields"}
autodoc_typehints = "none"          # the numpydoc sections carry the types
numpydoc_show_class_members = False  # autodoc lists the members; no autosummary tables
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

smartquotes = False                  # s' is a derivative, not a closing quote

html_theme = "alabaster"
html_static_path: list[str] = []


# The docstrings are plain text with ``|x|`` for an absolute value, which reStructuredText would
# read as a substitution reference: a bar outside an inline literal is escaped before the
# docstring is parsed (the docstrings have no grid tables or line blocks).
_LITERAL = re.compile(r"(``.+?``)")


def _escape_bars(app, what, name, obj, options, lines):
    for k, line in enumerate(lines):
        if "|" in line:
            lines[k] = "".join(part if part.startswith("``") else part.replace("|", r"\|")
                               for part in _LITERAL.split(line))


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars, priority=400)
