"""Every option of the simulator of a planned kick, in one dataclass.

The robot's own simulation facts (servo gains, coarse timestep, digital or analogue servos,
sole plates) are in its description, ``simulation:`` of ``models/robots/NAME.yaml``
(:class:`pedi_opt.robot.description.SimulationSpec`); a field left ``None`` here takes them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

__all__ = ["STICK_RATE", "SimSettings"]

#: Tangential slip decay rate of the toe-ball contact, in 1/contact_time: the slip of the
#: soft contact dies within a tenth of the contact, so the toe sticks to the ball as the
#: plan's impact law assumes (docs/simulation.md, "toe-ball friction").
STICK_RATE = 10.0


@dataclass(frozen=True)
class SimSettings:
    """Options of :func:`pedi_opt.sim.judge.simulate_solution` and its trials.

    Attributes:
        kp: Servo stiffness [N m/rad], scalar or per joint (model joint order); None: the
            robot's ``simulation.servo_kp``.
        kd: Servo damping [N m s/rad]; None: the robot's ``simulation.servo_kd``.
        timestep: Physics timestep near the foot-ball contact [s] (None: ``contact_time`` / 100).
        feedforward: Add the inverse-dynamics torques of the plan on the support foot
            (:func:`pedi_opt.sim.plan.solution_feedforward`) to the PD servos.
        coarse_timestep: Physics step away from the contact [s]; None: the robot's
            ``simulation.coarse_timestep``.
        control_dt: Control period (plan sampling, servo ticks, recording) [s].
        contact_time: Duration of the ball contacts [s] (sets the contact stiffness).
        floor_solref: solref of the sole-floor contacts.
        floor_solimp: solimp of the sole-floor contacts.
        impact_switch: Switch the servo reference to the post-impact plan at the detected
            contact (see :func:`pedi_opt.sim.kick.simulate_kick`).
        kicking_foot_floor: The kicking sole touches the floor too.
        noslip_iterations: MuJoCo ``noslip_iterations`` (0: none; a diagnostic only).
        floor_torsion: Torsional friction of the sole-floor contacts [m] (None: none; a
            diagnostic only: a flat sole's resistance to yaw comes from its four corner
            contacts' Coulomb friction).
        flight_timestep: Physics step of the ball's flight [s].
        t_after: Simulated time after the end of the plan [s].
        settle: Time [s] simulated before the plan's t = 0 with the robot holding the
            plan's first (resting) state, so the floor contacts build up.
        impratio: MuJoCo ``impratio``.
        ball_robot_solreffriction: Friction reference of the toe-ball pairs: ``"stick"``
            (slip decays within contact_time / :data:`STICK_RATE`, as Coulomb friction acting
            during the contact), None (MuJoCo's default contacts) or a solref pair.
        ball_robot_condim: condim of the toe-ball pairs (3: no torsional or rolling).
        fine_distance: The fine step is used only within this distance of the ball [m].
        digital_servo: PD torque computed at each control tick and held; None: the robot's
            ``simulation.digital_servo``.
        switch_after_contact: The post-impact reference starts after the contact ends.
        foot_calibration: Calibrate the ball-foot pairs by the foot drop test (False: they
            keep the floor drop test's parameters).
    """

    kp: object = None
    kd: object = None
    timestep: float | None = None
    feedforward: bool = True
    coarse_timestep: float | None = None
    control_dt: float = 2e-4
    contact_time: float = 1e-4
    floor_solref: tuple = (0.002, 1.0)
    floor_solimp: tuple = (0.999, 0.9999, 0.001, 0.5, 2.0)
    impact_switch: bool = True
    kicking_foot_floor: bool = True
    noslip_iterations: int = 0
    floor_torsion: float | None = None
    flight_timestep: float = 2e-5
    t_after: float = 0.2
    settle: float = 0.2
    impratio: float = 1.0
    ball_robot_solreffriction: object = "stick"
    ball_robot_condim: int = 3
    fine_distance: float | None = 5e-3
    digital_servo: bool | None = None
    switch_after_contact: bool = True
    foot_calibration: bool = True

    @classmethod
    def of(cls, settings: SimSettings | None = None, **overrides) -> SimSettings:
        """``settings`` (default: the defaults) with the fields in ``overrides`` replaced.

        Raises:
            TypeError: an override that is not a field (named in the message).
        """
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(overrides) - names)
        if unknown:
            raise TypeError(f"unknown simulator option {unknown[0]!r} (options: {', '.join(sorted(names))})")
        return dataclasses.replace(settings or cls(), **overrides)
