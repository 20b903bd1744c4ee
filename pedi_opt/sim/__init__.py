"""MuJoCo simulation of a planned kick: the judge (paper Section X).

- :mod:`pedi_opt.sim.settings`: :class:`~pedi_opt.sim.settings.SimSettings`, every simulator option.
- :mod:`pedi_opt.sim.ball`: the simulated ball, its contact calibration and drop tests, free flight.
- :mod:`pedi_opt.sim.model`: the MuJoCo model of a robot, a floor and a ball.
- :mod:`pedi_opt.sim.foot`: the foot drop test that calibrates the ball-foot contacts.
- :mod:`pedi_opt.sim.kick`: :func:`~pedi_opt.sim.kick.simulate_kick`, servos tracking a plan.
- :mod:`pedi_opt.sim.report`: the figures of a simulated kick and their text report.
- :mod:`pedi_opt.sim.plan`: a solution.json read, checked and resampled for the servos.
- :mod:`pedi_opt.sim.judge`: :func:`~pedi_opt.sim.judge.simulate_solution`, the closed-loop check.
- :mod:`pedi_opt.sim.trials`: perturbation trials and the landing spread.
- :mod:`pedi_opt.sim.output`: simulation.json and the text report of a judged kick.
- :mod:`pedi_opt.sim.demo`: a demo swing plan and the toe-ball contact experiment.

The simulator reads a solution and the robot; it never re-plans.
"""
