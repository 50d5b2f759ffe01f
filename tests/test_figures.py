"""FigurePool: figures drawn in forked workers come back in the order queued, a failing one
is an error in the caller (not a silently missing file), and without workers the same
figures are drawn in this process."""
import os
import sys

import pytest

from afsmc.analysis.plots import FigurePool


def write_pid(path, text):
    path.write_text(f"{text} {os.getpid()}")
    return path


def broken(path):
    raise ValueError(f"no such column: z_ref ({path.name})")


@pytest.mark.parametrize("processes", [0, 2])
def test_figures_come_back_in_the_order_queued(tmp_path, processes):
    paths = [tmp_path / f"f{k}.txt" for k in range(5)]
    with FigurePool(processes) as figures:
        for k, p in enumerate(paths):
            figures.draw(write_pid, p, k)
        got = figures.paths()
    assert got == paths
    assert [p.read_text().split()[0] for p in paths] == [str(k) for k in range(5)]
    here = {p.read_text().split()[1] for p in paths} == {str(os.getpid())}
    assert here == (processes == 0 or not sys.platform.startswith("linux"))


@pytest.mark.parametrize("processes", [0, 2])
def test_a_failing_figure_raises_in_the_caller(tmp_path, processes):
    with FigurePool(processes) as figures:
        figures.draw(write_pid, tmp_path / "a.txt", 0)
        figures.draw(broken, tmp_path / "b.png")
        with pytest.raises(ValueError, match="no such column"):
            figures.paths()


FUZZY_FIGURES = """
import sys
from pathlib import Path
from afsmc.analysis.plots import (FigurePool, plot_control_surface, plot_membership,
                                  prepare_fuzzy_figures)
from afsmc.fuzzy.paper_units import aux_unit, main_unit
out = Path(sys.argv[1])
main, aux = main_unit(), aux_unit()
prepare_fuzzy_figures(main, aux)
with FigurePool(2) as figures:
    figures.draw(plot_membership, main, out / "m.png", "main", ["x", "y"])
    figures.draw(plot_membership, aux, out / "a.png", "aux", ["x", "y", "z"])
    figures.draw(plot_control_surface, main, out / "s.png", "surface", ["x", "y", "z"])
    print(len(figures.paths()))
"""


def test_workers_inherit_the_compiled_fuzzy_code(tmp_path):
    """On an empty cache, the fuzzy figures' code is compiled once, in the parent: one compile
    notice, not one per worker."""
    import subprocess
    env = dict(os.environ, AFSMC_CACHE_DIR=str(tmp_path / "cache"))
    done = subprocess.run([sys.executable, "-c", FUZZY_FIGURES, str(tmp_path)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["3"]
    assert [line for line in done.stderr.splitlines() if line.startswith("afsmc:")] == [
        "afsmc: compiling the simulation code (once after install or upgrade; 10-30 s per "
        "controller type)..."]
    assert all((tmp_path / f).stat().st_size > 10_000 for f in ("m.png", "a.png", "s.png"))
