"""Permeability-impairment models (paper section 5, repaired) and their least-squares fitting.

Pure numerics (numpy, scipy): arrays in, arrays and dataclasses out. The independent variable of
every model is unit-agnostic, seconds or pore volumes injected; time-like parameters share it.
"""

from worker.models.cells_in_series import cells_in_series
from worker.models.fitting import (LOSSES, FitResult, ParameterEstimate, check_fit_options,
                                   fit_model)
from worker.models.registry import MODELS, Model, Parameter, get_model, propose_initial
from worker.models.single_cell import single_cell
from worker.models.slim_tube import log_cosh, long_tube, slim_tube

__all__ = [
    "LOSSES",
    "MODELS",
    "FitResult",
    "Model",
    "Parameter",
    "ParameterEstimate",
    "cells_in_series",
    "check_fit_options",
    "fit_model",
    "get_model",
    "log_cosh",
    "long_tube",
    "propose_initial",
    "single_cell",
    "slim_tube",
]
