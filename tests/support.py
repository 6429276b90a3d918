"""Names the tests share: project paths, tolerances and the hypothesis example budget.

Tests import them as ``from tests.support import ...``; fixtures live in ``tests/conftest.py`` (pytest finds
them, no test imports conftest). Each tolerance is defined here once, with the reason for its size.
"""

from __future__ import annotations

import os
from pathlib import Path

from hypothesis import settings

#: The repository root (README.md, pyproject.toml, tfs/, robots/, proofs/).
PROJECT_ROOT = Path(__file__).resolve().parents[1]

#: The full public datasets (not in the repository): $TFS_SHARED_DATA, else ../shared/data next to the checkout.
SHARED_DATA = Path(os.environ.get("TFS_SHARED_DATA", PROJECT_ROOT.parent / "shared" / "data"))

#: One expression evaluated through two code paths (CasADi vs numpy, compiled chunks vs per-tick planner):
#: equal up to a few round-offs of values of order 1 [rad, rad/s].
ATOL_SAME_MATH = 1e-12

#: One rigid-body quantity through two algorithms (aba(rnea(a)) = a; external forces vs J^T F): each sums
#: tens of products along the kinematic tree, so the round-off is that of a long chain, not of one expression.
ATOL_RIGID_BODY_PATHS = 1e-9


def scaled_examples(fraction: float) -> settings:
    """Hypothesis settings running a fraction of the active profile's ``max_examples`` (at least 1).

    Parameters
    ----------
    fraction : float
        Share of the profile's example count for a test whose examples are expensive; the profiles
        (``dev``, ``ci``, ``long`` in ``tests/conftest.py``) then scale every test together.

    Returns
    -------
    hypothesis.settings
        The active profile's settings with ``max_examples`` scaled.
    """
    return settings(max_examples=max(1, round(fraction * settings.default.max_examples)))
