"""Sweeps: many kick problems from one base problem, solved, stored and mapped.

- :mod:`pedi_opt.sweep.spec`: the sweep file (axes, ranges) and its cases.
- :mod:`pedi_opt.sweep.cases`: one case solved (and simulated), the warm-start tree.
- :mod:`pedi_opt.sweep.executors`: local process pool and Dask executors.
- :mod:`pedi_opt.sweep.run`: :func:`~pedi_opt.sweep.run.run_sweep`, progress and summary.
- :mod:`pedi_opt.sweep.store`: resumable storage (results.jsonl, states).
- :mod:`pedi_opt.sweep.atlas`: a stored sweep as a warm-start atlas.
"""
