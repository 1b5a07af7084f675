"""Optional progress bars: tqdm when it is installed, nothing otherwise."""

from __future__ import annotations

from typing import Any


def progress_bar(total: int, **options: Any):
    """A ``tqdm`` bar of ``total`` steps with tqdm's keyword ``options``, or None when tqdm is not installed."""
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, **options)
