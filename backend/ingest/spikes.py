"""Spikes: single points whose pressure drop jumps far from both neighbours.

Rule (robust, scale-free): with ``v`` the finite dP values in order (missing points skipped,
so a point's neighbours are the nearest logged ones), a point is a spike when its jumps to
the previous and to the next value have the same sign and both exceed ``SPIKE_FACTOR``
times the noise scale of successive differences, ``1.4826 * MAD(diff(v))`` (the MAD is the
median absolute deviation from the median: a few spikes, steps or a trend do not move it).
The scale is floored at ``SCALE_FLOOR`` times the median ``|v|``, so a noise-free log is not
flagged for rounding. A step (a rate change) jumps to one side only and is never a spike; a
point at either end has one neighbour and is never a spike. Two outliers in a row are not
caught (each has a neighbour close to it): the rule is for isolated transducer glitches.
"""

from __future__ import annotations

import numpy as np

SPIKE_FACTOR = 6.0
SCALE_FLOOR = 1e-3
MIN_POINTS = 5


def find_spikes(values: np.ndarray) -> np.ndarray:
    """Boolean mask (same shape as ``values``) of the spikes by the module's rule."""
    out = np.zeros(values.shape, dtype=bool)
    finite = np.flatnonzero(np.isfinite(values))
    v = values[finite]
    if v.size < MIN_POINTS:
        return out
    d = np.diff(v)
    scale = 1.4826 * float(np.median(np.abs(d - np.median(d))))
    scale = max(scale, SCALE_FLOOR * float(np.median(np.abs(v))), np.finfo(float).tiny)
    up = v[1:-1] - v[:-2]
    down = v[1:-1] - v[2:]
    spike = (np.sign(up) == np.sign(down)) & (np.minimum(np.abs(up), np.abs(down)) > SPIKE_FACTOR * scale)
    out[finite[1:-1][spike]] = True
    return out
