"""The ball-flight plot, kept here for imports written against this module.

Every plot lives in :mod:`pedi_opt.kick_plots` (one module, one look); this module only
re-exports :func:`pedi_opt.kick_plots.plot_ball_trajectory`.
"""

from __future__ import annotations

from .kick_plots import plot_ball_trajectory

__all__ = ["plot_ball_trajectory"]
