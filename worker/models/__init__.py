"""Permeability-impairment models (paper section 5, repaired; spec section 5) and their fitting.

Pure numerics (numpy, scipy, numba): arrays in, arrays and dataclasses out. The independent
variable of every model is time (s) or pore volumes injected (PV); time-like parameters share
its unit. Models resolved along the tube take the experiment's :class:`Conditions`.
"""

from worker.models.cells_in_series import cells_in_series
from worker.models.civan import cake_filtration, civan_power_law, gradual_pore_blocking, single_pore_blocking
from worker.models.comparison import ComparisonResult, ComparisonRow, compare_models, with_t_variants
from worker.models.conditions import Conditions, pore_volumes
from worker.models.filtration import deep_bed_filtration, solve_tube, wang_civan
from worker.models.fitting import (
                                 LOSSES,
                                 FitResult,
                                 ParameterEstimate,
                                 bind_conditions,
                                 check_fit_options,
                                 fit_model,
)
from worker.models.joint import JointDataset, JointDatasetResult, JointFitResult, fit_joint
from worker.models.registry import MODELS, Model, Parameter, get_model, missing_conditions, propose_initial
from worker.models.single_cell import single_cell
from worker.models.slim_tube import log_cosh, long_tube, slim_tube

__all__ = [
    "LOSSES",
    "MODELS",
    "ComparisonResult",
    "ComparisonRow",
    "Conditions",
    "FitResult",
    "JointDataset",
    "JointDatasetResult",
    "JointFitResult",
    "Model",
    "Parameter",
    "ParameterEstimate",
    "bind_conditions",
    "cake_filtration",
    "cells_in_series",
    "check_fit_options",
    "civan_power_law",
    "compare_models",
    "deep_bed_filtration",
    "fit_joint",
    "fit_model",
    "get_model",
    "gradual_pore_blocking",
    "log_cosh",
    "long_tube",
    "missing_conditions",
    "pore_volumes",
    "propose_initial",
    "single_cell",
    "single_pore_blocking",
    "slim_tube",
    "solve_tube",
    "wang_civan",
    "with_t_variants",
]
