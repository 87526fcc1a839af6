"""Shared fixtures and helpers for the test suite."""

import numpy as np
import pytest

from systems import NOMINAL_PLANT


@pytest.fixture
def half_estimates():
    """Initial estimates at half the nominal plant's true values."""
    return {key: NOMINAL_PLANT[key] / 2 for key in ('a1', 'a2', 'b0')}


def tracking_error(resp):
    """theta - yr of a response, as a plain array."""
    return np.asarray(resp.outputs['theta'] - resp.outputs['yr'])
