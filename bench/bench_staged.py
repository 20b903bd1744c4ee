"""The whole-kick NLP in stages, for a structure-exploiting solver (fatrop), against IPOPT on it.

fatrop (shipped with CasADi) solves optimal-control problems whose decision vector comes in stages
``x_0 u_0 x_1 u_1 ... x_N u_N`` tied by gap rows ``x_{k+1} = F_k(x_k, u_k)``: its Riccati recursion
costs a few small dense factorisations per stage instead of one sparse factorisation of the whole
KKT matrix. ``pedi_opt.kick.nlp.KickNLP`` is not written that way (its control points, durations and
impact unknowns are shared by many rows), so this bench re-writes the built NLP into stages, with
nothing changed in what it solves:

* stage k < K (K = control points - 3, one per B-spline segment of the kick): ``x_k`` = the control
  points k, k+1, k+2 and the kick duration; ``u_k`` = control point k+3 and the samples inside the
  segment (with the rest posture ``q_start`` at stage 0). A sample's rows see 4 consecutive
  control points, so every row of a segment lies in one stage;
* stage K (the impact): ``x_K`` = the last three control points of the kick and its duration; ``u_K``
  = the ball's launch velocity, the impact coordinates, the impact KKT unknowns, the goal slacks,
  the kick's last sample (the impact's, which the support impulse cone sees with
  ``ball.contact_time``), the recovery's duration and its control points 1 and 2 (its point 0 is the kick's last: the
  continuity rows become the gap rows);
* stages K+1 ... 2K: the recovery's segments as the kick's; stage 2K+1: its last three control
  points, with ``q_end``.

Shared variables (the durations) become states copied from stage to stage, and each row is
rewritten in the copies of its own stage. With ``--condensed`` the lifted samples ``Q, dQ, ddQ``
are replaced by their spline expressions (the lifting rows go), so that a stage's controls are one
control point and the support wrenches of its samples.

The whole NLP is expanded to SX (CasADi's own derivatives) for both solvers on the staged form, so
their function evaluations are slower than the default path's compiled samples: compare
iterations, objectives and the time per iteration spent in the linear systems (fatrop's
``compute_sd_time``, IPOPT's ``PDSystemSolverTotal``), not the total times. The baseline, in the same
process, is ``KickNLP.solve`` (IPOPT with MUMPS on the un-staged NLP, the default path).

Run: ``python bench/bench_staged.py problems/gr001_paper.yaml [--condensed] [--solvers fatrop,ipopt]
[--fatrop KEY=VALUE ...]``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from profile_solve import _option, captured_stdout_fd, parse_ipopt_output  # noqa: E402


@dataclass
class StagedNLP:
    """An NLP in fatrop's order: ``z = [x_0, u_0, ..., x_N, u_N]``, ``g = [gap_0, path_0, ..., path_N]``."""

    z: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX
    lbg: np.ndarray
    ubg: np.ndarray
    z0: np.ndarray
    p0: np.ndarray
    nx: list[int]
    nu: list[int]
    ng: list[int]
    dropped_rows: int

    @property
    def N(self) -> int:
        return len(self.nx) - 1


def _row_variables(g: ca.SX, x: ca.SX) -> list[set]:
    sp = ca.jacobian_sparsity(g, x)
    out = [set() for _ in range(g.numel())]
    for r, c in zip(sp.row(), sp.get_col()):
        out[r].add(c)
    return out


def stage_kick_nlp(nlp, condensed: bool = False) -> StagedNLP:
    """The built ``KickNLP`` ``nlp`` (default constraints, ``landing_robustness`` 0) in stages (module doc)."""
    from pedi_opt.kick.nlp import GAMMA_COST, _x_indices

    o, mo = nlp.opti, nlp.problem.motion
    if mo.landing_robustness > 0:
        raise SystemExit("bench_staged: motion.landing_robustness > 0 couples the impact with every stage")
    n, nj, Ns = mo.control_points, nlp.nj, mo.samples_per_phase
    K = n - 3
    X, P = o.x, o.p
    F = ca.Function("F", [X, P], [o.f, o.g]).expand()
    xs, ps = ca.SX.sym("x", X.numel()), ca.SX.sym("p", P.numel())
    f_sx, g_sx = F(xs, ps)
    x0 = np.array(o.debug.value(X, o.initial()), float).ravel()
    p0 = np.array(o.debug.value(P, o.value_parameters()), float).ravel()
    lbg = np.array(o.debug.value(o.lbg, o.value_parameters()), float).ravel()
    ubg = np.array(o.debug.value(o.ubg, o.value_parameters()), float).ravel()

    idx = {k: _x_indices(X, v) for k, v in nlp.var.items()}
    C = {ph: idx[f"C_{ph}"].reshape(nj, n).T for ph in ("kick", "rec")}  # C[ph][i] = control point i
    T = {ph: int(idx[f"T_{ph}"][0]) for ph in ("kick", "rec")}
    lifts = {ph: (gb,) for (*_, gb, _C, _T, ph) in nlp._lifts}
    # each sample's segment: the window of 4 control points its basis functions touch
    seg = {}
    for ph, (gb,) in lifts.items():
        seg[ph] = []
        for i in range(Ns):
            nz = np.flatnonzero(np.abs(gb.B0[i]) + np.abs(gb.B1[i]) + np.abs(gb.B2[i]) > 1e-12)
            s = min(max(int(nz.max()) - 3, 0), K - 1)
            assert nz.min() >= s
            # the kick's last sample (at the impact, on its last three points) in the impact stage: the
            # support sole's impulse cone adds its wrench over the contact time (ball.contact_time)
            seg[ph].append(K if ph == "kick" and i == Ns - 1 else s)
    sample_vars = {ph: [np.concatenate([idx[f"{a}_{ph}"].reshape(Ns, -1)[i] for a in ("Q", "dQ", "ddQ", "lam")])
                        for i in range(Ns)] for ph in ("kick", "rec")}
    lifted = set(np.concatenate([idx[f"{a}_{ph}"] for a in ("Q", "dQ", "ddQ") for ph in ("kick", "rec")]).tolist())
    sub_from, sub_to = [], []
    if condensed:  # Q, dQ, ddQ as their spline expressions; the lifting rows (samples and control points) go
        for ph, (gb,) in lifts.items():
            Cs, Ts = ca.reshape(xs[idx[f"C_{ph}"].tolist()], n, nj), xs[T[ph]]
            for a, B, scale in (("Q", gb.B0, 1), ("dQ", gb.B1, Ts), ("ddQ", gb.B2, Ts**2)):
                sub_from.append(xs[idx[f"{a}_{ph}"].tolist()])
                sub_to.append(ca.vec((ca.DM(B) @ Cs).T / scale))
        controls = set(np.concatenate([idx["C_kick"], idx["C_rec"]]).tolist())
        keep = [r for r, vs in enumerate(_row_variables(g_sx, xs)) if not (vs & lifted and vs & controls)]
        assert g_sx.numel() - len(keep) == 2 * 3 * Ns * nj, "only the lifting rows mix samples and control points"
        g_sx, lbg, ubg = g_sx[keep], lbg[keep], ubg[keep]
        g_sx = ca.substitute(g_sx, ca.vertcat(*sub_from), ca.vertcat(*sub_to))
        sample_vars = {ph: [idx[f"lam_{ph}"].reshape(Ns, 6)[i] for i in range(Ns)] for ph in ("kick", "rec")}

    def window(ph, k):
        return [*C[ph][k], *C[ph][k + 1], *C[ph][k + 2], T[ph]]

    def in_segment(ph, k):
        return [j for i in range(Ns) if seg[ph][i] == k for j in sample_vars[ph][i]]

    impact_vars = np.concatenate([idx[k] for k in ("v0", "phi0", "theta0", "Y", "Lam", "goal_over", "goal_under")])
    stages = [(window("kick", k), [*C["kick"][k + 3], *in_segment("kick", k), *(idx["q_start"] if k == 0 else [])],
               {}) for k in range(K)]
    stages.append((window("kick", K), [*impact_vars, *in_segment("kick", K), *C["rec"][1], *C["rec"][2], T["rec"]],
                   dict(zip(C["rec"][0].tolist(), C["kick"][n - 1].tolist()))))  # recovery's point 0 = kick's last
    stages += [(window("rec", j), [*C["rec"][j + 3], *in_segment("rec", j)], {}) for j in range(K)]
    stages.append((window("rec", K), list(idx["q_end"]), {}))
    covered = {int(i) for _, u, _ in stages for i in u} | set(stages[0][0]) | set(C["rec"][0].tolist())
    assert len(covered) == X.numel() - (len(lifted) if condensed else 0)

    zx = [ca.SX.sym(f"x{k}", len(s[0])) for k, s in enumerate(stages)]
    zu = [ca.SX.sym(f"u{k}", len(s[1])) for k, s in enumerate(stages)]
    maps = []
    for k, (xk, uk, alias) in enumerate(stages):
        m = {int(i): zx[k][a] for a, i in enumerate(xk)}
        m.update({int(i): zu[k][a] for a, i in enumerate(uk)})
        m.update({a: m[b] for a, b in alias.items()})
        maps.append(m)

    def in_stage(expr, k):
        keys = sorted(maps[k])
        return ca.substitute(expr, ca.vertcat(*[xs[i] for i in keys]), ca.vertcat(*[maps[k][i] for i in keys]))

    # each row in the first stage that holds all its variables
    avail = [set(m) for m in maps]
    names = {int(i): f"{k}[{a}]" for k in idx for a, i in enumerate(idx[k])}
    row_stage = []
    for r, vs in enumerate(_row_variables(g_sx, xs)):
        s = next((s for s in range(len(stages)) if vs <= avail[s]), None)
        if s is None:
            raise SystemExit(f"bench_staged: row {r} fits no stage: {sorted(names[v] for v in vs)[:12]}")
        row_stage.append(s)
    row_stage = np.array(row_stage)
    # the objective by stage: the motion cost's samples, the goal slacks' penalty at the impact
    pf = ca.Function("cost_scale", [P], [nlp.par["cost_scale"]])
    cs = int(np.argmax([float(pf(np.eye(P.numel())[i])) for i in range(P.numel())]))
    f_st, f_sum = [0.0] * len(stages), 0.0
    for ph, (gb,) in lifts.items():
        ds, dd = np.gradient(gb.s), idx[f"ddQ_{ph}"].reshape(Ns, nj)
        for i in range(Ns):
            term = ds[i] * xs[T[ph]] * ca.sumsqr(xs[dd[i].tolist()]) / ps[cs]
            if condensed:
                term = ca.substitute(term, ca.vertcat(*sub_from), ca.vertcat(*sub_to))
            k = seg[ph][i] + (0 if ph == "kick" else K + 1)
            f_st[k] = f_st[k] + in_stage(term, k)
            f_sum = f_sum + term
    slack = GAMMA_COST * ca.sum1(xs[np.r_[idx["goal_over"], idx["goal_under"]].tolist()])
    f_st[K] = f_st[K] + in_stage(slack, K)
    f_sum = f_sum + slack
    if condensed:
        f_sx = ca.substitute(f_sx, ca.vertcat(*sub_from), ca.vertcat(*sub_to))
    x_test = x0 + 0.1 * np.random.default_rng(0).standard_normal(x0.size)
    f_ref, f_split = (float(ca.Function("f", [xs, ps], [e])(x_test, p0)) for e in (f_sx, f_sum))
    assert abs(f_ref - f_split) <= 1e-9 * max(1.0, abs(f_ref)), (f_ref, f_split)  # the split is the objective

    g_parts, lb, ub, ng, dropped = [], [], [], [], 0
    for k in range(len(stages)):
        if k + 1 < len(stages):
            nxt = stages[k + 1][0]
            g_parts.append(ca.vertcat(*[zx[k + 1][a] - maps[k][int(i)] for a, i in enumerate(nxt)]))
            lb.append(np.zeros(len(nxt)))
            ub.append(np.zeros(len(nxt)))
        rs = np.flatnonzero(row_stage == k).tolist()
        gk = in_stage(g_sx[rs], k) if rs else ca.SX(0, 1)
        # the continuity rows become 0 == 0 at the impact stage
        kept = [a for a in range(gk.numel()) if ca.depends_on(gk[a], ca.vertcat(zx[k], zu[k]))]
        dropped += gk.numel() - len(kept)
        g_parts.append(gk[kept])
        lb.append(lbg[rs][kept])
        ub.append(ubg[rs][kept])
        ng.append(len(kept))
    z0 = np.concatenate([np.r_[x0[list(xk)], x0[list(uk)]] for xk, uk, _ in stages])
    return StagedNLP(z=ca.vertcat(*[ca.vertcat(zx[k], zu[k]) for k in range(len(stages))]), p=ps,
                     f=sum(f_st[1:], f_st[0]), g=ca.vertcat(*g_parts), lbg=np.concatenate(lb),
                     ubg=np.concatenate(ub), z0=z0, p0=p0, nx=[len(s[0]) for s in stages],
                     nu=[len(s[1]) for s in stages], ng=ng, dropped_rows=dropped)


def solve_staged(st: StagedNLP, solver: str, ipopt_options: dict, fatrop_options: dict,
                 convexify: str | None = None) -> dict:
    """Solve ``st`` with ``fatrop`` (its staged structure given) or ``ipopt``: iterations, objective,
    worst bound violation, solve time and time in the linear systems [s]."""
    prob = {"x": st.z, "p": st.p, "f": st.f, "g": st.g}
    if solver == "fatrop":
        S = ca.nlpsol("s", "fatrop", prob, {"structure_detection": "manual", "N": st.N, "nx": st.nx, "nu": st.nu,
                                            "ng": st.ng, "print_time": False, "fatrop": fatrop_options,
                                            **({"convexify_strategy": convexify} if convexify else {})})
    else:
        S = ca.nlpsol("s", "ipopt", prob, {"print_time": False, **{f"ipopt.{k}": v for k, v in ipopt_options.items()},
                                           "ipopt.print_timing_statistics": "yes", "ipopt.print_level": 5})
    with captured_stdout_fd() as out:
        t = time.perf_counter()
        sol = S(x0=st.z0, p=st.p0, lbg=st.lbg, ubg=st.ubg)
        wall = time.perf_counter() - t
    stats = S.stats()
    gv = np.array(sol["g"]).ravel()
    res = {"solver": solver, "iterations": int(stats.get("iter_count", 0)), "objective": float(sol["f"]),
           "success": bool(stats.get("success")), "status": str(stats.get("return_status")), "wall_s": wall,
           "violation": float(max(np.max(st.lbg - gv, initial=0.0), np.max(gv - st.ubg, initial=0.0)))}
    if solver == "fatrop":
        res["linear_s"] = float(stats["fatrop"]["compute_sd_time"])
    else:
        runs = parse_ipopt_output(out[0])
        res["linear_s"] = runs[-1]["timing"].get("PDSystemSolverTotal", {}).get("wall_s", float("nan")) \
            if runs else float("nan")
    return res


def baseline(nlp, ipopt_options: dict) -> dict:
    """``KickNLP.solve`` of the un-staged NLP (the default path), with IPOPT's timing split."""
    with captured_stdout_fd() as out:
        r = nlp.solve({**ipopt_options, "print_timing_statistics": "yes", "print_level": 5})
    runs = parse_ipopt_output(out[0])
    lin = runs[-1]["timing"].get("PDSystemSolverTotal", {}).get("wall_s", float("nan")) if runs else float("nan")
    viol = max(nlp.violations().values())
    return {"solver": "ipopt (KickNLP, default path)", "iterations": r.iterations,
            "objective": float(nlp.opti.debug.value(nlp.opti.f)), "success": r.success, "status": r.return_status,
            "wall_s": r.solve_time_s, "linear_s": lin, "violation": viol}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("problem", help="problem file (YAML)")
    ap.add_argument("--condensed", action="store_true",
                    help="replace the lifted samples by their spline expressions (smaller stages)")
    ap.add_argument("--solvers", default="fatrop,ipopt",
                    help="comma-separated solvers for the staged NLP: fatrop, ipopt (default: both)")
    ap.add_argument("--max-iter", type=int, default=500, help="iteration limit of every solve (default 500)")
    ap.add_argument("--convexify", choices=("regularize", "eigen-reflect", "eigen-clip"), default=None,
                    help="CasADi's convexification of the Lagrangian Hessian's stage blocks for fatrop (default: none)")
    ap.add_argument("--fatrop", type=_option, action="append", default=[], metavar="KEY=VALUE",
                    help="a fatrop option (e.g. mu_init=0.001); repeatable")
    args = ap.parse_args()

    import pedi_opt
    from pedi_opt.kick.nlp import IPOPT_OPTIONS

    ipopt = {k.split(".", 1)[1]: v for k, v in IPOPT_OPTIONS.items() if k.startswith("ipopt.")}
    ipopt["max_iter"] = args.max_iter
    fatrop = {"tol": ipopt.get("tol", 1e-8), "max_iter": args.max_iter, "print_level": 5,
              **dict(args.fatrop)}
    nlp = pedi_opt.build_kick_nlp(args.problem)
    t = time.perf_counter()
    st = stage_kick_nlp(nlp, condensed=args.condensed)
    print(f"{Path(args.problem).name}: {nlp.opti.nx} variables, {nlp.opti.ng} rows; staged "
          f"{'(condensed) ' if args.condensed else ''}in {time.perf_counter() - t:.1f} s: N = {st.N}, "
          f"{st.z.numel()} variables, {st.g.numel()} rows ({st.dropped_rows} continuity rows became gap rows)")
    print(f"  nx {st.nx}\n  nu {st.nu}\n  ng {st.ng}", flush=True)
    rows = [baseline(nlp, {"max_iter": args.max_iter})]
    for s in args.solvers.split(","):
        print(f"solving the staged NLP with {s} ...", file=sys.stderr, flush=True)
        rows.append(solve_staged(st, s.strip(), ipopt, fatrop, args.convexify))
    base = rows[0]
    print("\n| solver | NLP | iterations | objective | status | worst violation | linear systems per "
          "iteration [ms] | x baseline |")
    print("|---|---|---|---|---|---|---|---|")
    for i, r in enumerate(rows):
        per = 1e3 * r["linear_s"] / max(r["iterations"], 1)
        ratio = per / (1e3 * base["linear_s"] / max(base["iterations"], 1))
        name = r["solver"] + (f" ({args.convexify})" if i and r["solver"] == "fatrop" and args.convexify else "")
        print(f"| {name} | {'as built' if i == 0 else 'staged'} | {r['iterations']} | {r['objective']:.7g} | "
              f"{'ok' if r['success'] else 'failed'}: {r['status']} | {r['violation']:.1e} | {per:.1f} | "
              f"{ratio:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
