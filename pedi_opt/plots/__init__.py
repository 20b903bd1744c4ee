"""Figures of a solved kick and of a sweep, and the offline replay.

- :mod:`pedi_opt.plots.kick`: PNG figures of a solution (ball, toe, joints, ZMP, frames).
- :mod:`pedi_opt.plots.sweep`: PNG maps of a sweep.
- :mod:`pedi_opt.plots.show`: the HTML / GIF replay of a solution and its simulation.

They read a solution (and the robot), never the planner.
"""
