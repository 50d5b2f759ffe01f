"""afsmc: depth control of underactuated AUVs around the AFSMC of Chen et al. (2019).

Layers (imports point one way, down this list):
params, models -> design, fuzzy -> control -> sim -> scenario -> analysis, campaign, tune,
report, export, interop (python-control), gym (Gymnasium) -> cli. The optional libraries are
imported only by the layers that use them.
"""
import sys as _sys

# The afsmc program (console script, python -m afsmc, python -m afsmc.cli): from this first
# statement on, Ctrl-C exits 130 without a traceback. A first guess from sys.argv alone, with
# modules already loaded; afsmc._lazy decides (and undoes it in any other process).
if _sys.argv and (_sys.argv[0] == "-m" or _sys.argv[0].endswith(
        ("afsmc", "afsmc.exe", "afsmc-script.py", "afsmc-script.pyw"))):
    import _signal as _sig
    import os as _os

    def _exit_interrupted(signum, frame):
        try:
            _os.write(2, b"afsmc: interrupted\n")
        finally:
            _os._exit(130)
    _exit_interrupted.afsmc_exits = True
    _sig.signal(_sig.SIGINT, _exit_interrupted)

from ._lazy import program_start as _program_start  # noqa: E402

_program_start()
__version__ = "0.1.0"
