"""Shared test helpers: a dense textbook Kalman filter reference built on filterpy."""

from __future__ import annotations

from robot_agent.threads import single_thread_blas

single_thread_blas()  # before numpy loads

import numpy as np  # noqa: E402
import pytest  # noqa: E402


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20080301)
