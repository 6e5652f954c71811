"""Input checks and number formatting shared by the task-space modules."""

import numpy as np

from ..errors import SpecError


def _vec3(value, name):
    v = np.asarray(value, dtype=float).ravel()
    if v.size == 2:                      # planar input: z = 0
        v = np.append(v, 0.0)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise SpecError(name, f'expected 3 finite numbers [x, y, z], got {value!r}')
    return v


def _s_array(s):
    return np.atleast_1d(np.asarray(s, dtype=float)).ravel()


def _fmt(v):
    return '[' + ', '.join(f'{x:.6g}' for x in np.ravel(v)) + ']'


def _positive(value, name):
    if value is None:
        return None
    v = float(value)
    if not (np.isfinite(v) and v > 0):
        raise SpecError(name, f'must be a positive number, got {value!r}')
    return v
