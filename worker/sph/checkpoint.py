"""Checkpoints: the complete state in one compressed ``.npz``, restartable bit for bit.

Keys: the state arrays (``x y vx vy rho C P kind mass nsx nsy``, plus ``ax ay`` with the
velocity-Verlet integrator, and ``changed_at``), ``step``, the series so
far, ``K_init`` (NaN if not set), the index of the next snapshot, deposit counters, and the
configuration as JSON (``config_json``), checked on restart so that a checkpoint is only
continued with the physics it was made with. Written to a temporary name and renamed, so a
crash mid-write never leaves a truncated checkpoint under the final name. A paired run
(``lattice_pair``) keeps its second lattice's state and extras in the same file, under the
prefix :data:`PARTNER_PREFIX`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from worker.sph.integrator import OPTIONAL_ARRAYS, STATE_ARRAYS, State

# Fields that may differ between the checkpointed run and its continuation.
RUN_CONTROL_FIELDS = {"t_end", "checkpoint_every", "chunk_steps", "threads", "snapshot_times",
                      "series_every", "stop_when_steady", "steady_tolerance", "steady_window",
                      "steady_min_time"}
# Values of fields added later, for checkpoints written before they existed.
# The deposit treatment of 2026-12-16 (pair viscosity, capture relaxation, enclosed pockets)
# changed the physics: a checkpoint from before it is refused by a run with the new defaults,
# naming those fields, rather than continued with other physics.
LEGACY_DEFAULTS = {"integrator": "midpoint", "deposit_min_age": 0.0, "recapture_delay": 0.0,
                   "drive": "force", "U": None, "Re": None, "drive_response_time": None,
                   "g_max": None, "capture_time": None, "capture_relax_time": 0.0,
                   "enclosed_share": 0.0, "deposit_pair_viscosity": "arithmetic",
                   "seal_pockets": False, "lattice_pair": False}
#: Key prefix of a paired run's second lattice (its arrays, and its extras after ``extra_``).
PARTNER_PREFIX = "partner_"


def write_checkpoint(path: Path, arrays: dict[str, np.ndarray], step: int,
                     extra: dict[str, Any], config: dict) -> None:
    """The state's arrays, its step, ``extra`` (keys prefixed ``extra_``) and the
    configuration (JSON) in one file, written to a temporary name and renamed (the 2-D and
    3-D runs' checkpoints)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    # Any: mypy matches a ** dict against savez_compressed's allow_pickle: bool as well as **kwds
    payload: dict[str, Any] = dict(arrays)
    payload["step"] = np.int64(step)
    payload["config_json"] = np.array(json.dumps(config, sort_keys=True))
    for k, v in extra.items():
        payload["extra_" + k] = np.asarray(v)
    np.savez_compressed(tmp, **payload)
    os.replace(tmp, path)


def read_checkpoint(path: Path, names: tuple[str, ...]
                    ) -> tuple[dict[str, np.ndarray], int, dict[str, Any], dict]:
    """The arrays of ``names`` the file has, the step, the extras and the configuration."""
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k].copy() for k in names if k in z.files}
        step = int(z["step"])
        config = json.loads(str(z["config_json"]))
        extra = {k[6:]: z[k].copy() for k in z.files if k.startswith("extra_")}
    return arrays, step, extra, config


def save_checkpoint(path: Path, state: State, extra: dict[str, Any], config: dict,
                    partner: tuple[State, dict[str, Any]] | None = None) -> None:
    """One state and its extras; ``partner``: a paired run's second lattice, stored beside
    them under :data:`PARTNER_PREFIX` (both lattices are at the same step)."""
    arrays, extra = state.arrays(), dict(extra)
    if partner is not None:
        arrays.update({PARTNER_PREFIX + k: v for k, v in partner[0].arrays().items()})
        extra.update({PARTNER_PREFIX + k: v for k, v in partner[1].items()})
    write_checkpoint(path, arrays, state.step, extra, config)


def load_checkpoint(path: Path, prefix: str = "") -> tuple[State, dict[str, Any], dict]:
    """The state, extras and configuration (with :data:`LEGACY_DEFAULTS` for fields added
    since); ``prefix = PARTNER_PREFIX``: a paired run's second lattice (KeyError without one)."""
    names = tuple(prefix + k for k in STATE_ARRAYS + OPTIONAL_ARRAYS)
    arrays, step, extra, config = read_checkpoint(path, names)
    if prefix:
        if prefix + STATE_ARRAYS[0] not in arrays:
            raise KeyError(f"{path.name} holds no second lattice (no {prefix}* arrays)")
        extra = {k[len(prefix):]: v for k, v in extra.items() if k.startswith(prefix)}
    else:
        extra = {k: v for k, v in extra.items() if not k.startswith(PARTNER_PREFIX)}
    arrays = {k[len(prefix):]: v for k, v in arrays.items()}
    return State(**arrays, step=step), extra, {**LEGACY_DEFAULTS, **config}


def physics_mismatch(a: dict, b: dict) -> list[str]:
    """Config keys (other than run control) whose values differ."""
    keys = (set(a) | set(b)) - RUN_CONTROL_FIELDS
    return sorted(k for k in keys if a.get(k) != b.get(k))
