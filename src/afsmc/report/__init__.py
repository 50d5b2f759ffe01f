"""Evidence reports: one self-contained HTML page per output folder (docs/report.md).

``afsmc report DIR`` on a ``paper``, ``simulate``, ``compare``, ``campaign`` or ``tune`` folder
writes ``DIR/report.html`` from the folder's own files: the provenance, the design and its
checks, the results with their intervals and figures, and the file's requirements with
pass/fail. Layer: above campaign and tune, below the CLI.
"""
from .._lazy import lazy_exports

__all__ = ["REPORT", "write_report"]
__getattr__, __dir__ = lazy_exports(__name__, {
    "REPORT": "build",
    "write_report": "build",
})
