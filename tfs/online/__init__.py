"""Streaming learning: a movement model learned while its demonstration arrives, sample by sample.

* :mod:`tfs.online.stream`: the causal velocity and segment cuts (the batch thresholds, online);
* :mod:`tfs.online.learner`: :class:`OnlineLearner`, recursive least squares with forgetting (paper eq. 8) per
  DOF while the primitives run at a provisional goal, each segment re-based at its true goal when it closes;
* :mod:`tfs.online.replay`: :func:`learn_online`, a recording replayed through the learner (in real time or as
  fast as it goes) with the error over time.
"""

from __future__ import annotations

from .learner import OnlineError, OnlineLearner, batch_equivalent, rls_solver
from .replay import OnlineRun, TimelineRow, learn_online
from .stream import LaggedVelocity, OnlineCuts

__all__ = ["OnlineLearner", "OnlineError", "batch_equivalent", "rls_solver", "LaggedVelocity", "OnlineCuts",
           "learn_online", "OnlineRun", "TimelineRow"]
