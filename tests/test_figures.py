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
