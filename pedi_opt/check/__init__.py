"""The dense re-check of a planned kick with Pinocchio, independent of :mod:`pedi_opt.kick`.

- :mod:`pedi_opt.check.validation`: :func:`~pedi_opt.check.validation.evaluate_trajectory`.
"""
