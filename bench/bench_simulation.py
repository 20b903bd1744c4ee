"""Measurements of the MuJoCo validation quoted in docs/simulation.md.

Run: ``python bench/bench_simulation.py [out/gr001_paper/solution.json]``. Not part of the test
suite (about a minute; the GR-001 factor table, with a solution path, about 4 more).
"""

from __future__ import annotations

import time

import numpy as np

from pedi_opt.ballistics import solve_launch
from pedi_opt.simulation import (
    SimBall, SoleSpec, ball_contact_solref, demo_swing_plan, drop_test, measure_toe_ball_contact,
    simulate_ball_flight, simulate_kick,
)

np.set_printoptions(precision=5, suppress=True)


def drop_tests():
    print("== drop test (h = 0.2 m)")
    for e in (0.5, 0.74, 0.9):
        for dt in (1e-5, 2e-5, 5e-5):
            lin = ball_contact_solref(e, timestep=dt, calibrate=False)
            cal = ball_contact_solref(e, timestep=dt)
            r = drop_test(e, SimBall(restitution=e), timestep=dt, contact=cal)
            print(f"e={e} dt={dt:g}: linear-model e={lin.measured_e:.4f}  calibrated e={r.e:.4f} "
                  f"(height {r.e_height:.4f}) zeta {lin.damping_ratio:.4f}->{cal.damping_ratio:.4f} "
                  f"contact {r.contact_duration * 1e3:.3f} ms pen {r.max_penetration * 1e3:.3f} mm")


def flights():
    print("== free flight, paper example")
    L = solve_launch([0.09, -0.02, 0.0243], [0.29, 0, 0.0243], -0.2618)
    for integ in ("RK4", "implicitfast"):
        for dt in (1e-3, 1e-4, 2e-5):
            f = simulate_ball_flight(L.start, L.v0, timestep=dt, integrator=integ)
            print(f"{integ} dt={dt:g}: landing error {np.linalg.norm(f['landing_point'] - L.goal) * 1e3:.4f} mm")


def toe_ball():
    print("== toe (0.3 kg plate) hits a resting ball, v_toe = 1.3898 m/s")
    for el in (0.2618, 0.0, -0.2):
        for floor in (True, False):
            r = measure_toe_ball_contact(elevation=el, ball_floor_contact=floor)
            print(f"elev {el:+.3f} floor={floor}: v0 {r['v0']} pred {r['predicted_v0']} speed err "
                  f"{r['speed_error_pct']:+.2f}% dir err {r['direction_error_deg']:.2f} deg omega {r['omega0']} "
                  f"floor impulse {r['floor_impulse']} contact {r['contact_duration'] * 1e3:.3f} ms")


def talos_kick_timesteps():
    import example_robot_data as erd

    print("== Talos scripted kick: timestep study")
    r = erd.load("talos")
    m = r.model
    toe = (0.1, 0.0, 0.006)
    plan = demo_swing_plan(m, m.referenceConfigurations["half_sitting"], "left_sole_link", "right_sole_link", toe_offset=toe)
    soles = [SoleSpec("left_sole_link", 0.21, 0.138, (-0.005, 0)), SoleSpec("right_sole_link", 0.21, 0.138, (-0.005, 0))]
    xb = plan["toe"][0, 0] + 0.0243 + 0.02
    k = int(np.argmax(plan["toe"][:, 0] >= xb - 0.0243))
    for lift in (0.012, 0.0):
        for ff in (True,):
            ref = None
            for dt in (1e-5, 2e-5, 5e-5):
                t0 = time.perf_counter()
                rep = simulate_kick(
                    r.urdf, plan["t"], plan["q"], plan["v"], plan["joint_names"], ball_start=(xb, -0.085),
                    soles=soles, toe_body="right_sole_link", toe_offset=toe, timestep=dt, coarse_timestep=5e-4,
                    t_after=0.3, impact_time=plan["t"][k], ball_floor_contact=ff,
                    planned_toe_velocity=plan["toe_velocity"][k],
                )
                ref = rep["landing_point"] if ref is None else ref
                print(f"dt={dt:g} ball_floor={ff}: landing {rep['landing_point']} (vs 1e-5: "
                      f"{np.linalg.norm(rep['landing_point'] - ref) * 1e3:.2f} mm) v0 {rep['launch_v0']} "
                      f"omega0 {rep['launch_omega0']} contact {rep['contact_duration'] * 1e3:.3f} ms "
                      f"wedging {rep['wedging_ratio']:.3f} floor impulse {rep['ball_floor_impulse_during_kick']} "
                      f"toe v err {rep['toe_velocity_error_pct']:.2f}% tilt {rep['max_tilt_deg']:.2f} "
                      f"zmp {rep['min_zmp_margin']:.4f} wall {time.perf_counter() - t0:.1f}s")
        break  # only the default lift: the plan is fixed


#: The factor table of docs/simulation.md ("GR-001: what the launch error came from"):
#: each row overrides the simulate_solution defaults.
GR001_FACTORS = [
    ("defaults", {}),
    ("old defaults (analogue PD, dynamic toe-ball contact, 2 us steps everywhere)",
     {"ball_robot_solreffriction": None, "digital_servo": False, "switch_after_contact": False,
      "fine_distance": None, "timestep": 2e-6}),
    ("dynamic toe-ball contact (MuJoCo's default friction reference)", {"ball_robot_solreffriction": None}),
    ("dynamic toe-ball contact, impratio 100", {"ball_robot_solreffriction": None, "impratio": 100}),
    ("stick rate 3/T", {"ball_robot_solreffriction": (-0.0, -3e4)}),
    ("stick rate 30/T", {"ball_robot_solreffriction": (-0.0, -3e5)}),
    ("condim 4", {"ball_robot_condim": 4}),
    ("condim 6", {"ball_robot_condim": 6}),
    ("analogue servo", {"digital_servo": False}),
    ("switch at the first tick", {"switch_after_contact": False}),
    ("dt 2 us", {"timestep": 2e-6}),
    ("dt 0.5 us", {"timestep": 5e-7}),
    ("contact 0.05 ms", {"contact_time": 5e-5}),
    ("contact 0.25 ms", {"contact_time": 2.5e-4}),
    ("noslip 0", {"noslip_iterations": 0}),
    ("no kicking-foot floor contact", {"kicking_foot_floor": False}),
]


def gr001_factors(solution="out/gr001_paper/solution.json"):
    """The GR-001 factor table: solve first with ``pedi-opt solve problems/gr001_paper.yaml -o out/gr001_paper``."""
    from pedi_opt.simulate_solution import simulate_solution

    print(f"== GR-001 closed loop, {solution}")

    def angles(v):
        return np.arctan2(v[2], np.hypot(v[0], v[1])), np.arctan2(v[1], v[0])

    for label, opts in GR001_FACTORS:
        r = simulate_solution(solution, None, plots=False, **opts)
        v0, pv = np.asarray(r["launch_v0"]), np.asarray(r["planned_v0"])
        de = 1e3 * (np.asarray(angles(v0)) - np.asarray(angles(pv)))
        print(f"{label}: landing {r['landing_error_pct']:.3f} % apex {100 * r['apex_ratio']:.2f} % toe "
              f"{r['toe_velocity_error_pct']:.3f} % |v0| {100 * (np.linalg.norm(v0) / np.linalg.norm(pv) - 1):+.3f} % "
              f"elevation {de[0]:+.2f} mrad heading {de[1]:+.2f} mrad spin {r['launch_omega0']} "
              f"wall {r['total_wall_time']:.1f} s")


if __name__ == "__main__":
    import sys

    drop_tests()
    flights()
    toe_ball()
    talos_kick_timesteps()
    if len(sys.argv) > 1:
        gr001_factors(sys.argv[1])
