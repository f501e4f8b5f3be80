"""Shared fixtures: the shipped model and its Pinocchio twin built from our URDF."""

from __future__ import annotations

import numpy as np
import pytest

from predyn.model.io import load_model


@pytest.fixture(scope="session")
def model():
    return load_model()


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def random_state(model, rng, scale=1.0):
    """q within the joint ranges, velocities ~2 rad/s, accelerations ~10 rad/s²."""
    lo = np.array([max(d.lower, -1.5) for d in model.dofs])
    hi = np.array([min(d.upper, 1.5) for d in model.dofs])
    q = rng.uniform(lo, hi)
    return q, scale * rng.uniform(-2, 2, model.n_dof), scale * rng.uniform(-10, 10, model.n_dof)
