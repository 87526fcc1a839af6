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


def scaled_difference(a, b):
    """Largest |a - b| over rows, each scaled by max(1, max |a|)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    scale = np.maximum(1.0, np.max(np.abs(a), axis=1, keepdims=True))
    return float(np.max(np.abs(a - b) / scale))
