"""Case (i) in general-purpose PDE tools (py-pde, FiPy) next to heapflow's grid solver.

Run from the repository root::

    pip install py-pde fipy                     # or: pip install -e ".[bench]"
    PYTHONPATH=src python benchmarks/bench_general_tools.py            # t = t_20
    PYTHONPATH=src python benchmarks/bench_general_tools.py --quick    # n = 10, 20, 40

Benchmark item 3 of issue 3 (about 11 minutes on 2 shared cores, most of it numba
compiling py-pde in every ``PDE.solve`` call and FiPy's per-step Python overhead).
The problem is the one of ``bench_grid.py``'s work-precision table: case (i), empty
bed, r(0, t) = r0 = 0.1, v = 1, v_u = 1/0.3, theta_f = 0.5, errors at t = t_20 against
``heapflow.exact.empty_constant``, dx = L/n with L the layer width (Eq. e8).

py-pde set-up (what a researcher would write with it, nothing heapflow-specific):

- ``pde.PDE`` with the two fields of Eq. (e1),
  ``r_t = v d_dx_forward(r) + v_u S(r) (d_dx_backward(h) - theta_f)`` and
  ``h_t = -v_u S(r) (d_dx_backward(h) - theta_f)``: upwind differences (r comes
  from the right, the exchange fronts of h climb from the left) and the same h_x in
  both equations, so h + r is conserved up to the boundaries.
- The switch S ("exchange only where r > 0"): ``sharp`` is ``heaviside(r, 0)``
  (0 at r = 0; sympy's default H(0) = 1/2 would deposit on the bare bed);
  ``smooth`` is ``tanh(max(r, 0) / eps)`` with eps = 0.01 r0.
- Fixed domain [-X, 0], X = 1.3 |x_f(t)| from the closed form, rounded up to whole
  cells of the heapflow dx, so the cell centres are heapflow's. Boundary conditions:
  h zero gradient on both sides (h_x is a backward difference, so only the left
  ghost is ever read: the wall is an outflow boundary for h, which climbs at v_u);
  r zero gradient at x = -X and, at the wall, either py-pde's Dirichlet
  ``{"value": r0}`` ("wall value": the ghost cell is 2 r0 - r_N, so the face value
  is r0, but the upwind wall flux v * ghost is then v (2 r0 - r_N) instead of
  v r0, an O(dx) excess of grains) or ``{"virtual_point": r0}`` ("wall
  ghost": ghost cell = r0, the exact upwind flux v r0).
- Solvers: ``euler`` with a fixed dt = 0.9 dx / max(v, v_u) (heapflow's upwind step,
  shrunk slightly so that t is a whole number of steps), and the default of
  ``PDE.solve`` without dt, adaptive Euler (py-pde's error control, tolerance 1e-4).
  Backend numba.

FiPy set-up: see :func:`run_fipy` (implicit upwind, smooth switch lagged by one
step; v_u dt/dx = 0.9 as above, and 0.3, see ``FIPY_RUNS``).

Timing: ``time.process_time``. For py-pde, "solve()" is one ``PDE.solve`` call as a
user makes it: py-pde compiles its stepping loop with numba in every call, and the
first call in a process also compiles the operators (reported separately as the cold
start). "stepping" is a second run of an already compiled stepper (the numerical
work alone). For heapflow, "solve()" is ``hf.solve`` after a JIT warm-up and
"stepping" its ``stats["cpu_time"]``. FiPy has no compile step: both are its loop.

Fronts: "foot" is ``heapflow.diagnostics.foot`` (leftmost x with h + r > 1e-6,
reconstructed in the first wet cell, as ``Solution.front``); "edge" is the leftmost
crossing of h + r = r0/10 (linear interpolation), against the same crossing of the
exact profile. The foot sees every grain laid down ahead of the pile; the edge is
insensitive to a thin spurious deposit and shows whether the pile itself lags or
runs ahead. Both at t and, for the "mean" columns, at the event times t_2 ... t_19.
"mass err" is (total h + r) / (v r0 t) - 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import bench_grid  # the machine line, shared with the grid benchmark
import numpy as np

import heapflow as hf
from heapflow import exact
from heapflow.diagnostics import foot

MAT = hf.Material(v=1.0, v_u=1.0 / 0.3, theta_f=0.5)
R0 = 0.1
EPS = 0.01 * R0  # width of the smooth switch
CFL = 0.9  # max(v, v_u) dt / dx of the fixed-step runs (heapflow's upwind default)
TINY = 1e-6  # h + r above this counts as pile for the foot
EDGE = 0.1 * R0  # level of h + r whose leftmost crossing is the "edge" of the pile
BUDGET = 300.0  # [s] skip a py-pde resolution predicted to take longer than this
# FiPy costs ~20 ms of Python per step whatever the grid: (v_u dt/dx, resolutions) run.
# v_u dt/dx = 0.9 goes unstable after t_8 (the first full run also had n = 40:
# 214 s, no better); 0.3 is stable but 3x the steps, so n = 10 only (~150 s).
FIPY_RUNS = ((0.9, (10, 20)), (0.3, (10,)))
WALL = {  # r at x = 0: py-pde's Dirichlet (face value r0), or the ghost cell = r0
    "value": {"value": R0},
    "ghost": {"virtual_point": R0},
}
SWITCH = {
    "sharp": "heaviside(r, 0)",
    "smooth": "tanh((r + abs(r)) / (2 * eps))",
}


def machine() -> str:
    import numba
    import pde

    try:
        import fipy

        fipy_ver = f", FiPy {fipy.__version__}"
    except ImportError:
        fipy_ver = ""
    return (
        f"{bench_grid.machine()}, NumPy {np.__version__}, numba {numba.__version__}, "
        f"py-pde {pde.__version__}{fipy_ver}"
    )


def edge(x, u, level=EDGE):
    """Leftmost crossing of h + r = level, linear between samples [L]."""
    i = int(np.argmax(u > level))
    if u[i] <= level:
        return float(x[-1])
    if i == 0:
        return float(x[0])
    return float(x[i - 1] + (level - u[i - 1]) / (u[i] - u[i - 1]) * (x[i] - x[i - 1]))


def exact_edge(ex, t):
    xf = float(ex.front(t))
    xs = np.linspace(xf - 1e-3, min(0.0, xf + 0.5), 200_001)
    return edge(xs, ex.h(xs, t) + ex.r(xs, t))


def errors(ex, x, r, h, t):
    """L1(h), L1(r), foot error, edge error, relative mass error at time t."""
    dx = float(x[1] - x[0])
    eh = float(np.abs(h - ex.h(x, t)).sum() * dx)
    er = float(np.abs(r - ex.r(x, t)).sum() * dx)
    ef = foot(x, r + h, TINY) - float(ex.front(t))
    ee = edge(x, r + h) - exact_edge(ex, t)
    em = float((r + h).sum() * dx / (MAT.v * R0 * t) - 1.0)
    return eh, er, ef, ee, em


class PyPDECase:
    """Case (i) as a py-pde problem on a fixed grid of spacing dx."""

    def __init__(self, dx: float, t_end: float, x_front: float, switch: str, wall):
        import pde

        self.pde = pde
        n_cells = int(np.ceil(1.3 * abs(x_front) / dx))
        self.grid = pde.CartesianGrid([(-n_cells * dx, 0.0)], n_cells)
        self.x = self.grid.axes_coords[0]
        s = SWITCH[switch]
        rhs = {
            "r": f"v * d_dx_forward(r) + vu * {s} * (d_dx_backward(h) - thf)",
            "h": f"-vu * {s} * (d_dx_backward(h) - thf)",
        }
        self.eq = pde.PDE(
            rhs,
            bc_ops={
                "r:*": {"x-": {"derivative": 0}, "x+": WALL[wall]},
                "h:*": {"derivative": 0},
            },
            consts={"v": MAT.v, "vu": MAT.v_u, "thf": MAT.theta_f, "eps": EPS},
        )
        steps = int(np.ceil(t_end / (CFL * dx / max(MAT.v, MAT.v_u))))
        self.dt = t_end / steps

    def state(self):
        pde = self.pde
        return pde.FieldCollection(
            [pde.ScalarField(self.grid, 0.0, label="r"),
             pde.ScalarField(self.grid, 0.0, label="h")]
        )  # fmt: skip

    def solve(self, t_end: float, adaptive: bool, sample_times):
        """One ``PDE.solve`` call as a user makes it, with a tracker at sample_times.

        Returns (final state, CPU, steps, [(t, r, h) at the sample times]).
        """
        pde = self.pde
        if not adaptive:  # the fixed stepper takes round((t1 - t0) / dt) steps
            sample_times = [round(s / self.dt) * self.dt for s in sample_times]
        traj = []
        tracker = pde.CallbackTracker(
            lambda st, tt: traj.append((tt, st[0].data.copy(), st[1].data.copy())),
            interrupts=list(sample_times),
        )
        kw = {} if adaptive else {"dt": self.dt, "adaptive": False}
        c0 = time.process_time()
        out, info = self.eq.solve(
            self.state(), t_range=t_end, solver="euler", tracker=tracker,
            ret_info=True, **kw,
        )  # fmt: skip
        cpu = time.process_time() - c0
        t_final = float(info["controller"]["t_final"])
        assert abs(t_final - t_end) < 1e-9 * t_end, (t_final, t_end)
        return out, cpu, int(info["solver"]["steps"]), traj

    def stepping(self, t_end: float, adaptive: bool):
        """CPU time of a run of an already compiled stepper, and its final state."""
        solver = self.pde.EulerSolver(self.eq, backend="numba", adaptive=adaptive)
        state = self.state()
        stepper = solver.make_stepper(state, self.dt)
        stepper(state, 0.0, self.dt)  # the first call compiles the loop (numba)
        state = self.state()
        c0 = time.process_time()
        t = stepper(state, 0.0, t_end)
        cpu = time.process_time() - c0
        assert abs(t - t_end) < 1e-9 * t_end, (t, t_end)
        return cpu, state


def run_pypde(ex, n, t, switch, wall, adaptive, sample_times):
    dx = ex.layer_width / n
    case = PyPDECase(dx, t, float(ex.front(t)), switch, wall)
    final, cpu_solve, steps, traj = case.solve(t, adaptive, sample_times)
    cpu_step, again = case.stepping(t, adaptive)
    if not adaptive:  # the same fixed steps: both runs agree to round-off
        assert np.allclose(again.data, final.data, rtol=0.0, atol=1e-12)
    x = case.x
    eh, er, ef, ee, em = errors(ex, x, final[0].data, final[1].data, t)
    errs = np.array([errors(ex, x, rr, hh, tt)[2:4] for tt, rr, hh in traj])
    assert len(errs) == len(sample_times), (len(errs), len(sample_times))
    label = "adaptive Euler" if adaptive else f"Euler, v_u dt/dx = {CFL:g}"
    return {
        "tool": "py-pde",
        "solver": f"{label}, {switch} switch, wall {wall}",
        "n": n,
        "cells": x.size,
        "steps": steps,
        "cpu_solve": cpu_solve,
        "cpu_step": cpu_step,
        "eh": eh,
        "er": er,
        "ef": ef,
        "ee": ee,
        "em": em,
        "ef_mean": float(np.mean(np.abs(errs[:, 0]))),
        "ee_mean": float(np.mean(np.abs(errs[:, 1]))),
        "traj": [(tt, *e) for (tt, _, _), e in zip(traj, errs, strict=True)],
    }


def run_fipy(ex, n, t, switch, sample_times, cfl=CFL):
    """Case (i) in FiPy: implicit upwind transport, exchange lagged one step.

    Each step solves h first (``UpwindConvectionTerm`` with the face velocity
    v_u S(r_old), source v_u theta_f S(r_old); the wall face is made an outflow face
    with FiPy's ``ImplicitSourceTerm(coeff.divergence)`` idiom, since FiPy's exterior
    convective flux is zero by default), then r (``UpwindConvectionTerm`` at -v,
    ``r.constrain(r0, facesRight)`` at the wall, outflow at x = -X, and the source
    -(h - h_old)/dt, so h + r is conserved).
    """
    import fipy as fp

    dx = ex.layer_width / n
    n_cells = int(np.ceil(1.3 * abs(float(ex.front(t))) / dx))
    shift = np.array([[-n_cells * dx]])  # cells on [-X, 0]
    mesh = fp.Grid1D(nx=n_cells, dx=dx) + shift
    x = np.asarray(mesh.cellCenters[0].value)
    r = fp.CellVariable(mesh=mesh, value=0.0, hasOld=True)
    h = fp.CellVariable(mesh=mesh, value=0.0, hasOld=True)
    r.constrain(R0, mesh.facesRight)
    if switch == "sharp":
        sw = (r.old > 0) * 1.0
    else:
        sw = fp.numerix.tanh((r.old + abs(r.old)) / (2 * EPS))
    u_h = (MAT.v_u * sw).faceValue * [[1.0]]
    at_wall = fp.FaceVariable(mesh=mesh, value=0.0, rank=1)
    at_wall.setValue(1.0, where=mesh.facesRight)
    at_left = fp.FaceVariable(mesh=mesh, value=0.0, rank=1)
    at_left.setValue(-MAT.v, where=mesh.facesLeft)
    steps = int(np.ceil(t / (cfl * dx / max(MAT.v, MAT.v_u))))
    dt = t / steps
    eq_h = (
        fp.TransientTerm(var=h)
        + fp.UpwindConvectionTerm(coeff=u_h, var=h)
        + fp.ImplicitSourceTerm(coeff=(u_h * at_wall).divergence, var=h)
        == MAT.v_u * MAT.theta_f * sw
    )
    eq_r = (
        fp.TransientTerm(var=r)
        + fp.UpwindConvectionTerm(coeff=((-MAT.v,),), var=r)
        + fp.ImplicitSourceTerm(coeff=at_left.divergence, var=r)
        == -(h - h.old) / dt
    )
    marks = {round(s / dt): s for s in sample_times}
    traj = []
    c0 = time.process_time()
    for k in range(1, steps + 1):
        r.updateOld()
        h.updateOld()
        eq_h.solve(var=h, dt=dt)
        eq_r.solve(var=r, dt=dt)
        if k in marks:
            traj.append((k * dt, np.array(r.value), np.array(h.value)))
    cpu = time.process_time() - c0
    rr, hh = np.array(r.value), np.array(h.value)
    eh, er, ef, ee, em = errors(ex, x, rr, hh, t)
    errs = np.array([errors(ex, x, a, b, tt)[2:4] for tt, a, b in traj])
    return {
        "tool": "FiPy",
        "solver": f"implicit Euler, v_u dt/dx = {cfl:g}, {switch} switch",
        "n": n,
        "cells": x.size,
        "steps": steps,
        "cpu_solve": cpu,
        "cpu_step": cpu,
        "eh": eh,
        "er": er,
        "ef": ef,
        "ee": ee,
        "em": em,
        "ef_mean": float(np.mean(np.abs(errs[:, 0]))),
        "ee_mean": float(np.mean(np.abs(errs[:, 1]))),
        "traj": [(tt, *e) for (tt, _, _), e in zip(traj, errs, strict=True)],
    }


def run_heapflow(ex, n, t, scheme, sample_times):
    p = hf.Problem(material=MAT, inflow=hf.ConstantInflow(r0=R0))
    dx = ex.layer_width / n
    c0 = time.process_time()
    sol = hf.solve(p, t, t_eval=[t], dx=dx, scheme=scheme, n_record=3)
    cpu = time.process_time() - c0
    x = sol.x
    eh, er, ef, ee, em = errors(ex, x, sol.r[-1], sol.h[-1], t)
    traj = hf.solve(p, t, t_eval=sample_times, dx=dx, scheme=scheme, n_record=3)
    errs = np.array(
        [
            errors(ex, traj.x, traj.r[j], traj.h[j], tt)[2:4]
            for j, tt in enumerate(sample_times)
        ]
    )
    return {
        "tool": "heapflow",
        "solver": scheme,
        "n": n,
        "cells": sol.stats["cells"],
        "steps": sol.stats["steps"],
        "cpu_solve": cpu,
        "cpu_step": sol.stats["cpu_time"],
        "eh": eh,
        "er": er,
        "ef": ef,
        "ee": ee,
        "em": em,
        "ef_mean": float(np.mean(np.abs(errs[:, 0]))),
        "ee_mean": float(np.mean(np.abs(errs[:, 1]))),
        "traj": [(tt, *e) for tt, e in zip(sample_times, errs, strict=True)],
    }


def front_table(ex, rows, n, events) -> str:
    """Signed foot / edge errors at some event times t_k, every tool, dx = L/n."""
    sel = [d for d in rows if d["n"] == n]
    head = "| t_k | t | exact x_f | " + " | ".join(
        f"{d['tool']} {d['solver']}" for d in sel
    )
    out = [head + " |", "|" + "---|" * (3 + len(sel))]
    for k in events:
        j = k - 2  # sample_times are t_2, t_3, ...
        tk = sel[0]["traj"][j][0]
        cells = " | ".join(
            f"{d['traj'][j][1]:+.1e} / {d['traj'][j][2]:+.1e}" for d in sel
        )
        out.append(f"| t_{k} | {tk:.3f} | {float(ex.front(tk)):.4f} | {cells} |")
    return "\n".join(out)


def row(d) -> str:
    return (
        f"| {d['tool']} | {d['solver']} | L/{d['n']} | {d['cells']} | {d['steps']} | "
        f"{d['cpu_solve']:.3f} | {d['cpu_step']:.3f} | {d['eh']:.2e} | "
        f"{d['er']:.2e} | {d['ef']:+.1e} | {d['ef_mean']:.1e} | {d['ee']:+.1e} | "
        f"{d['ee_mean']:.1e} | {d['em']:+.1e} |"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="n = 10, 20, 40 only")
    ap.add_argument("--no-fipy", action="store_true", help="py-pde only")
    ap.add_argument("--event", type=int, default=20, help="t = t_EVENT (default 20)")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore", category=UserWarning, module="pde")
    ns = (10, 20, 40) if args.quick else (10, 20, 40, 80)
    ex = exact.empty_constant(MAT, R0)
    t = float(ex.event_time(args.event))
    sample_times = [float(ex.event_time(k)) for k in range(2, args.event)]

    c0 = time.process_time()
    import pde  # noqa: F401  (py-pde cold start, part 1: the import)

    cpu_import = time.process_time() - c0
    env = (
        f"PYTHONPATH={os.environ['PYTHONPATH']} " if "PYTHONPATH" in os.environ else ""
    )
    cmd = " ".join([os.path.basename(sys.executable), *sys.argv])
    print(f"Command: `{env}{cmd}`\n")
    print(f"Machine: {machine()} (time.process_time, single-threaded runs)\n")
    print(
        f"Case (i), v = {MAT.v:g}, v_u = 1/0.3, theta_f = {MAT.theta_f:g}, "
        f"r0 = {R0:g}, t = t_{args.event} = {t:.3f}, L = {ex.layer_width:.4f}, "
        f"x_f(t) = {float(ex.front(t)):.4f}\n"
    )

    # py-pde cold start, part 2: the first PDE.solve in this process.
    cold_case = PyPDECase(
        ex.layer_width / ns[0], t, float(ex.front(t)), "sharp", "value"
    )
    _, cpu_first, _, _ = cold_case.solve(t, False, [])

    # heapflow JIT warm-up (bench_grid.py does the same).
    p = hf.Problem(material=MAT, inflow=hf.ConstantInflow(r0=R0))
    for scheme in ("characteristic", "upwind"):
        hf.solve(p, 0.1, dx=0.01, scheme=scheme)

    rows = []
    for scheme in ("characteristic", "upwind"):
        for n in ns:
            rows.append(run_heapflow(ex, n, t, scheme, sample_times))
    skipped = []
    configs = (
        (False, "sharp", "value"),
        (False, "smooth", "value"),
        (False, "smooth", "ghost"),
        (True, "sharp", "value"),
    )
    for adaptive, switch, wall in configs:
        last = None
        for n in ns:
            # One resolution up: twice the cells and (fixed dt) twice the steps.
            if last is not None and 4.0 * last > BUDGET:
                skipped.append(f"{adaptive=}/{switch}/{wall} n={n}")
                continue
            d = run_pypde(ex, n, t, switch, wall, adaptive, sample_times)
            last = d["cpu_step"] + d["cpu_solve"]
            rows.append(d)

    fipy_note = ""
    if not args.no_fipy:
        try:
            import fipy

            c0 = time.process_time()
            fipy_ver = fipy.__version__
            for cfl, ns_fipy in FIPY_RUNS:
                for n in ns_fipy:
                    if n in ns:
                        rows.append(run_fipy(ex, n, t, "smooth", sample_times, cfl))
            fipy_note = (
                f"FiPy {fipy_ver} (scipy LU solver), {time.process_time() - c0:.0f} s "
                f"CPU in all; runs (v_u dt/dx, n): {FIPY_RUNS}.\n"
            )
        except ImportError:
            fipy_note = "FiPy not installed: no FiPy rows.\n"

    print(
        f"py-pde cold start: `import pde` {cpu_import:.1f} s, then the first "
        f"`PDE.solve` in the process (Euler, fixed dt, sharp switch, dx = L/{ns[0]}) "
        f"{cpu_first:.1f} s CPU, nearly all numba compiling py-pde's operators and "
        f"stepping loop.\n"
    )
    if fipy_note:
        print(fipy_note)
    print(
        "| tool | scheme / solver | dx | cells | steps | CPU solve() [s] | "
        "CPU stepping [s] | L1(h) | L1(r) | foot err | mean foot err | edge err | "
        "mean edge err | mass err |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for d in rows:
        print(row(d))
    n_top = 40 if 40 in ns else max(ns)
    events = [k for k in (2, 3, 4, 6, 8, 12, 16, 19) if k < args.event]
    print(
        f"\nSigned foot / edge error (numerical minus exact; negative = downhill of "
        f"the exact front) at event times, dx = L/{n_top}:\n"
    )
    print(front_table(ex, rows, n_top, events))
    load = os.getloadavg()
    print(f"\nLoad average at the end (1, 5, 15 min): {load[0]:.1f}, {load[1]:.1f}, "
          f"{load[2]:.1f} on {os.cpu_count()} cores.")  # fmt: skip
    if skipped:
        print(f"\nSkipped (predicted over {BUDGET:.0f} s): {', '.join(skipped)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
