"""The robot: descriptions, models and the robot's side of the impact (paper Sections VI-VII).

- :mod:`pedi_opt.robot.description`: robot descriptions (``models/robots/NAME.yaml``).
- :mod:`pedi_opt.robot.model`: the Pinocchio model of a description (:class:`RobotModel`).
- :mod:`pedi_opt.robot.rotations`: roll-pitch-yaw rotation matrices.
- :mod:`pedi_opt.robot.rbd`: symbolic (CasADi) rigid-body algorithms.
- :mod:`pedi_opt.robot.contact_wrench`: the contact wrench cone of a rectangular sole.
- :mod:`pedi_opt.robot.foot_geometry`: the kicking foot's collision geometry.
- :mod:`pedi_opt.robot.zmp`: a sampled motion's velocities, accelerations and ZMP (numeric).
- :mod:`pedi_opt.robot.impact_pose`: inverse kinematics at the impact, eq (26).
- :mod:`pedi_opt.robot.impact`: the robot's impulsive contact model, eqs (27)-(33).
- :mod:`pedi_opt.robot.impact_law`: the toe velocity an impact needs (numeric, Pinocchio).
- :mod:`pedi_opt.robot.sensitivity`: first-order landing spread under model errors.

Nothing here reads a :class:`~pedi_opt.problem.KickProblem` by import: functions that take
one use only its fields.
"""
