"""Shared test helpers: a dense textbook Kalman filter reference built on filterpy."""

from __future__ import annotations

from kernels.loading import install_numba_hooks
from sqkf.threads import single_thread_blas

single_thread_blas()  # before numpy loads
install_numba_hooks()  # numba loads here as in every process `sqkf` starts

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

# property tests draw their examples deterministically (same examples every run, no database)
settings.register_profile("deterministic", derandomize=True, database=None, deadline=None)
settings.load_profile("deterministic")


def pytest_collection_modifyitems(session: pytest.Session, config: pytest.Config, items: list[pytest.Item]) -> None:
    """The `long` tests first, one every few others over the first half of the run: with tests
    handed out one at a time (`make test`), they start early and on different workers, so that
    their waits overlap the others' work and none of them is the last to end."""
    long = [item for item in items if item.get_closest_marker("long")]
    if not long:
        return
    rest = [item for item in items if not item.get_closest_marker("long")]
    gap = max(1, len(rest) // (2 * len(long)))
    ordered: list[pytest.Item] = []
    for k, item in enumerate(long):
        ordered.append(item)
        ordered.extend(rest[k * gap:(k + 1) * gap])
    ordered.extend(rest[len(long) * gap:])
    items[:] = ordered


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20080301)


@pytest.fixture
def local_system():
    """Factory fixture: ``with local_system(3, rounds=1) as system`` starts the env and robots
    as real processes (sqkf.harness.LocalSystem) and tears them down."""
    from sqkf.harness import LocalSystem

    started: list[LocalSystem] = []

    def make(n_robots: int = 3, **kwargs):  # type: ignore[no-untyped-def]
        system = LocalSystem(n_robots, **kwargs)
        started.append(system)
        return system

    yield make
    for system in started:
        system.__exit__(None, None, None)


@pytest.fixture(scope="session")
def recorded_run(tmp_path_factory):
    """An MCAP recording of a real in-process run of the step protocol (tests/recorded.py) and
    every (key, payload) published, collected apart from the recorder: made once per worker, and
    only read."""
    from recorded import record_inprocess_run

    path = tmp_path_factory.mktemp("rec") / "run.mcap"
    return path, record_inprocess_run(path)


@pytest.fixture(scope="session")
def recording_path(recorded_run):
    return recorded_run[0]
