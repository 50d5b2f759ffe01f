"""Layer 8 (above sim and scenario): the controller leaves the simulator (docs/export-c.md).

* :func:`generate_c` / :class:`CSource` (:mod:`.c_code`): C99 source of a configured
  controller, every law of the family;
* :func:`check_c` (:mod:`.c_check`): compile it with the system C compiler, load it through
  ctypes and fly it in closed loop against the package's plant, comparing its fin command with
  the compiled Python controller's at every sample (with an estimator, its estimate with the
  Python estimator's too: :class:`CNavigator`, :func:`nav_reference_step`);
* :mod:`.commands`: ``afsmc export c`` and ``afsmc export fis``.
"""
from .._lazy import lazy_exports

__all__ = ["CController", "CCheck", "CNavigator", "CSource", "CompileError", "NoCompiler",
           "check_c", "compile_shared", "find_compiler", "generate_c", "nav_reference_step"]
__getattr__, __dir__ = lazy_exports(__name__, {
    "CSource": "c_code",
    "generate_c": "c_code",
    "CController": "c_check",
    "CCheck": "c_check",
    "CNavigator": "c_check",
    "nav_reference_step": "c_check",
    "CompileError": "c_check",
    "NoCompiler": "c_check",
    "check_c": "c_check",
    "compile_shared": "c_check",
    "find_compiler": "c_check",
})
