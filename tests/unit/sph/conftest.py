import numpy as np
import pytest

from worker.sph.neighbours import NeighbourList


def jittered_lattice(n: int, dx: float = 1.0, jitter: float = 0.25, seed: int = 1):
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(n), np.arange(n))
    x = ((i + 0.5) * dx).ravel() + rng.uniform(-jitter, jitter, n * n) * dx
    y = ((j + 0.5) * dx).ravel() + rng.uniform(-jitter, jitter, n * n) * dx
    L = n * dx
    return np.mod(x, L), np.mod(y, L), L


@pytest.fixture
def jittered():
    x, y, L = jittered_lattice(30)
    h = 2.5
    nl = NeighbourList(L, L, h, 0.1 * h)
    nl.build(x, y)
    return x, y, L, h, nl
