import numpy as np
import pytest

from afsmc.analysis.paper_setup import PaperSetup


@pytest.fixture(scope="session")
def setup():
    return PaperSetup()


@pytest.fixture(scope="session")
def model(setup):
    return setup.model()


@pytest.fixture(scope="session")
def design(setup, model):
    return setup.design(model)


@pytest.fixture
def rng():
    return np.random.default_rng(20190401)
