"""Benchmark of pedi_opt.robot.rbd: symbolic build time and evaluation time vs Pinocchio.

Run from the checkout root: ``python bench/bench_rbd.py``.

For each robot (GR-001 if models/gr001/gr001.urdf exists, Talos, G1) and each
Function it prints:

* build: median over 5 runs of the time to build that Function on a *fresh*
  CasadiRobot (so it includes the shared symbolic passes it needs), ms;
* call: median per-call time of ``f(q, ...)`` from Python with numpy arguments
  (includes CasADi's Python/DM conversion overhead), us;
* vm: median per-call time through ``Function.buffer()`` (preallocated buffers,
  no conversions: the cost IPOPT sees when the Function is embedded), us;
* pin: median per-call time of the equivalent Pinocchio numeric call, us;
* call/pin and vm/pin ratios.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from pedi_opt.robot.rbd import CasadiRobot  # noqa: E402

GR001_URDF = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "models", "gr001", "gr001.urdf")
FOOT_FRAMES = {"talos": "left_sole_link", "g1": "left_ankle_roll_link", "gr001": "l_sole"}
BUILD_RUNS = 5


def load_robots() -> list[tuple[str, pin.Model]]:
    import example_robot_data

    robots = []
    if os.path.exists(GR001_URDF):
        robots.append(("gr001", pin.buildModelFromUrdf(GR001_URDF, pin.JointModelFreeFlyer())))
    else:
        print("(skipping gr001: models/gr001/gr001.urdf not found)")
    for name in ("talos", "g1"):
        robots.append((name, example_robot_data.load(name).model))
    return robots


def median_time(fn, calls: int, repeats: int = 7) -> float:
    """Median over `repeats` batches of the mean time of one call, seconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times)


def vm_caller(fun, args):
    """Low-overhead evaluator of a casadi.Function on fixed numpy arguments."""
    buf, f_eval = fun.buffer()
    keep = []
    for i, x in enumerate(args):
        arr = np.ascontiguousarray(x, dtype=float)
        keep.append(arr)
        buf.set_arg(i, memoryview(arr))
    for i in range(fun.n_out()):
        out = np.zeros(fun.nnz_out(i))
        keep.append(out)
        buf.set_res(i, memoryview(out))

    def call(_hold=(fun, buf, keep)):  # the buffer does not own its Function or arrays
        f_eval()

    return call


def cases(model: pin.Model, data: pin.Data, foot: str, q, v, a):
    """(label, builder(robot) -> Function, args, equivalent Pinocchio call)."""
    fid = model.getFrameId(foot)
    lwa = pin.LOCAL_WORLD_ALIGNED

    def pin_placement():
        pin.forwardKinematics(model, data, q)
        return pin.updateFramePlacement(model, data, fid)

    def pin_velocity():
        pin.forwardKinematics(model, data, q, v)
        return pin.getFrameVelocity(model, data, fid, lwa)

    def pin_acceleration():
        pin.forwardKinematics(model, data, q, v, a)
        return pin.getFrameClassicalAcceleration(model, data, fid, lwa)

    def pin_wrench():
        tau = pin.rnea(model, data, q, v, a)
        return pin.XYZQUATToSE3(q[:7]).act(pin.Force(tau[:6]))

    return [
        ("frame_placement", lambda r: r.frame_placement(foot), (q,), pin_placement),
        ("frame_jacobian", lambda r: r.frame_jacobian(foot), (q,),
         lambda: pin.computeFrameJacobian(model, data, q, fid, lwa)),
        ("frame_velocity", lambda r: r.frame_velocity(foot), (q, v), pin_velocity),
        ("frame_acceleration", lambda r: r.frame_acceleration(foot), (q, v, a), pin_acceleration),
        ("com", lambda r: r.com(), (q,), lambda: pin.centerOfMass(model, data, q)),
        ("com_jacobian", lambda r: r.com_jacobian(), (q,), lambda: pin.jacobianCenterOfMass(model, data, q)),
        ("mass_matrix", lambda r: r.mass_matrix(), (q,), lambda: pin.crba(model, data, q)),
        ("rnea", lambda r: r.rnea(), (q, v, a), lambda: pin.rnea(model, data, q, v, a)),
        ("base_wrench_world", lambda r: r.base_wrench_world(), (q, v, a), pin_wrench),
        ("integrate", lambda r: r.integrate(), (q, v), lambda: pin.integrate(model, q, v)),
    ]


def bench_robot(name: str, model: pin.Model, calls: int = 2000) -> list[tuple]:
    model.lowerPositionLimit[:3] = -1.0
    model.upperPositionLimit[:3] = 1.0
    pin.seed(0)
    np.random.seed(0)
    data = model.createData()
    q = pin.randomConfiguration(model)
    v, a = np.random.randn(model.nv), np.random.randn(model.nv)
    rows = []
    for label, build, args, pin_call in cases(model, data, FOOT_FRAMES[name], q, v, a):
        build_times = []
        for _ in range(BUILD_RUNS):
            robot = CasadiRobot(model)
            t0 = time.perf_counter()
            fun = build(robot)
            build_times.append(time.perf_counter() - t0)
        t_call = median_time(lambda fun=fun, args=args: fun(*args), calls // 4)
        t_vm = median_time(vm_caller(fun, args), calls)
        t_pin = median_time(pin_call, calls)
        rows.append((name, f"{model.nv}", label, statistics.median(build_times) * 1e3,
                     t_call * 1e6, t_vm * 1e6, t_pin * 1e6))
    return rows


def main() -> None:
    """Command line (see the module docstring)."""
    import argparse

    argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter).parse_args()
    header = ("robot", "nv", "function", "build ms", "call us", "vm us", "pin us", "call/pin", "vm/pin")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join("---" for _ in header) + "|")
    for name, model in load_robots():
        for robot, nv, label, t_build, t_call, t_vm, t_pin in bench_robot(name, model):
            print(f"| {robot} | {nv} | {label} | {t_build:.1f} | {t_call:.1f} | {t_vm:.2f} | "
                  f"{t_pin:.2f} | {t_call / t_pin:.1f} | {t_vm / t_pin:.2f} |", flush=True)


if __name__ == "__main__":
    main()
