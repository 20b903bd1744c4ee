"""Measurements of the MuJoCo validation quoted in docs/simulation.md.

Run: ``python bench/bench_simulation.py``. Not part of the test suite (about a minute).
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


if __name__ == "__main__":
    drop_tests()
    flights()
    toe_ball()
    talos_kick_timesteps()
