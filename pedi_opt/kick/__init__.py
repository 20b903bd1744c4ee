"""The whole-kick motion: splines, the kick NLP and the plan at any time.

- :mod:`pedi_opt.kick.splines`: clamped cubic B-splines and the constraint grid.
- :mod:`pedi_opt.kick.hermite`: the cubic Hermite interpolator of sampled motions.
- :mod:`pedi_opt.kick.nlp`: :class:`~pedi_opt.kick.nlp.KickNLP`, the whole kick as one CasADi Opti.
- :mod:`pedi_opt.kick.sampling`: a solved kick at any time from its B-splines.
"""
