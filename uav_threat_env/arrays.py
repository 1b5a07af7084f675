"""Read-only numpy arrays, for the immutable snapshots the env hands out."""

from __future__ import annotations

import numpy as np


def readonly(array, copy: bool = True) -> np.ndarray:
    """A read-only float64 array of ``array``: a copy, or (``copy=False``) a view that numpy will not let
    anyone make writeable again, so the original stays protected too."""
    array = np.array(array, dtype=np.float64) if copy else array.view()
    array.flags.writeable = False
    return array
