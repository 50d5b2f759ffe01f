import numpy as np
import pytest

from afsmc.analysis.paper_setup import paper_scenario


@pytest.fixture(scope="session")
def scenario():
    """The paper's Case 2 scenario (AFSMC, uncertain model)."""
    return paper_scenario("afsmc", "uncertain")


@pytest.fixture(scope="session")
def model(scenario):
    return scenario.design_model()


@pytest.fixture(scope="session")
def design(scenario):
    return scenario.design()


@pytest.fixture
def rng():
    return np.random.default_rng(20190401)


def pytest_addoption(parser):
    parser.addoption(
        "--corpus", action="append", default=[], metavar="sample|all|TEXT",
        help="bad-input corpus cases for tests/test_bad_input_corpus.py: 'sample' (the "
             "default: a fixed, seeded sample of about 30), 'all' (every case, about 35 "
             "minutes), or TEXT: the cases whose id contains it; repeatable")


def pytest_report_header(config):
    chosen = config.getoption("corpus") or ["sample"]
    if chosen == ["sample"]:
        from bad_input_helpers import SAMPLE_SEED, SAMPLE_SIZE
        return (f"bad-input corpus: a sample of {SAMPLE_SIZE} cases (seed {SAMPLE_SEED}); "
                "--corpus=all for every case")
    return f"bad-input corpus: --corpus={' --corpus='.join(chosen)}"


@pytest.fixture(autouse=True)
def _degradations_stay_in_their_test():
    """A test that simulates a degraded numba (a refused option, a missing internal) records it
    in afsmc.jit's registry; restore the registry after each test, so that
    tests/test_numba_surface.py sees only the degradations of the process itself."""
    from afsmc import jit
    saved = dict(jit._degraded)
    yield
    jit._degraded.clear()
    jit._degraded.update(saved)
