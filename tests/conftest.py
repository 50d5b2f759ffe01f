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
