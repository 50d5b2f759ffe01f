"""The compiled closed loop against a plain-Python run of the very same code.

With NUMBA_DISABLE_JIT=1 every @njit function is the Python function the reader reads; the
kernel, plant, fins, sensors, laws and fuzzy units then run as ordinary Python. Both runs must
agree (speed issue: no second "fast copy" of an equation).
"""
import json
import os
import subprocess
import sys

import numpy as np


SCRIPT = """
import json, sys
import numpy as np
from afsmc.scenario import Scenario
sc = Scenario.load(sys.argv[1])
spec = sc.spec.model_copy(update={"duration": 0.3, "window": None})
res = Scenario(spec, sc.folder, sc.source).run()
print(json.dumps(res.log[0, : res.n_logged[0]].tolist()))
"""


def _run(name: str, jit: bool) -> np.ndarray:
    env = dict(os.environ, NUMBA_DISABLE_JIT="0" if jit else "1")
    out = subprocess.run([sys.executable, "-c", SCRIPT, name], env=env, capture_output=True,
                         text=True, check=True).stdout
    return np.array(json.loads(out))


def test_compiled_equals_plain_python_paper_case():
    a, b = _run("paper_case2_afsmc_uncertain", True), _run("paper_case2_afsmc_uncertain", False)
    assert a.shape == b.shape and a.shape[0] == 301
    assert np.abs(a - b).max() < 1e-12


def test_compiled_equals_plain_python_sea_case():
    """Nonlinear plant, fins, noisy sampled sensors, waves, yo-yo reference."""
    a, b = _run("yoyo_noise_waves", True), _run("yoyo_noise_waves", False)
    assert np.abs(a - b).max() < 1e-12
    from afsmc.sim.closed_loop import L_Z, L_ZMEAS
    assert np.any(a[:, L_ZMEAS] != a[:, L_Z])     # z_meas differs from z: noise was on
