"""Pore-scale SPH solver (paper section 3, spec ``physics.md`` section 2).

Public API::

    from worker.sph import SPHConfig, run
    result = run(SPHConfig(nx=1, t_end=1e-3), "out/")   # RunResult: series, summary, state

Pure numerics (NumPy, Numba, SciPy): no web, queue or database imports.
"""

from worker.sph.config import SPHConfig, dimensionless_groups, gebart_square
from worker.sph.similarity import SimilaritySpec
from worker.sph.simulation import RunResult, RunUnstable, run

__all__ = ["RunResult", "RunUnstable", "SPHConfig", "SimilaritySpec", "dimensionless_groups",
           "gebart_square", "run"]
