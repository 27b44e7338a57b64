"""Driver of the grid solver for the model options beyond the paper.

:func:`solve_grid` hands a :class:`~heapflow.params.Problem` whose ``model`` is not
the paper's to :func:`solve_models`; the paper's path in :mod:`.solver` is not
touched. The options (``heapflow.Model``) and their equations, with the exact
solutions the tests use, are in ``docs/beyond.md``:

- exchange ``"thin"``: rate gamma r (h_x - theta_f) instead of v_u (h_x - theta_f);
- velocity ``"linear"``: v(r) = g r / 2 (flux g r^2 / 2), Godunov scheme;
- geometry ``"axisymmetric"``: a cone fed at the edge of a disk of radius a, with
  rho = a - x; area-weighted cells, so (rho (h + r))_t = (rho v r)_x exactly;
- ``far_wall = L``: a silo closed at x = -L (no flux; rolling grains stop there).

The kernels are in :mod:`._kernels_models` (grid layout drawn there), their NumPy
twins in :mod:`._reference_models`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from ..diagnostics import foot, wall_extrapolate
from ..params import Problem
from ..physics import deposit_slope, layer_width
from ..resolution import inflow_pulses
from ..solution import Solution
from .solver import (
    _GUARD,
    MAX_CELL_UPDATES,
    _call_inflow,
    _cell_means,
    _centres,
    _check_positive,
    _check_times,
    _inflow_means,
    _initial_extent,
    _rolling_means,
    assemble_solution,
    char_substeps,
    check_grid_size,
    check_initial_mass,
    check_n_record,
    pad_outputs,
    pulse_dx,
    run_record,
    warn_unresolved,
)

__all__ = ["MODEL_SCHEMES", "model_weights", "solve_models"]

#: Schemes of the model options: "characteristic" for a constant v, "godunov" for
#: v(r) = g r / 2 (the default "characteristic" is mapped to it).
MODEL_SCHEMES = ("characteristic", "godunov")


def model_weights(n: int, dx: float, feed_radius: float | None):
    """Cell and face area weights of the grid [L or -].

    Returns
    -------
    wc, wf : ndarray, shape (n + 1,)
        Planar (``feed_radius`` None): ones. Axisymmetric: wc[i] = rho_i = a - x_i
        (cell centres), wc[n] = a; wf[i] = rho at face i-1/2, wf[n] = a (the disk
        edge). The content of cell i per radian is wc[i] * dx * (cell average).
    """
    if feed_radius is None:
        return np.ones(n + 1), np.ones(n + 1)
    a = float(feed_radius)
    wc = np.append(a - _centres(n, dx), a)
    wf = a + dx * (n - np.arange(n + 1, dtype=float))
    return wc, wf


_S_MAX = 0.8  # largest h shift per sub-step [cells] (as in the kernels)
_K_CAP = 4096  # most h sub-steps the kernels pick
_BATCH = 16  # Godunov steps per kernel call (each batch re-chooses dt)
_MAX_RETRIES = 60  # halvings of a rejected Godunov batch before giving up


def _godunov_dt(r_max: float, g: float, vu: float, gam: float, cfl: float, dx):
    """Step [T] of the Godunov scheme for a layer no thicker than ``r_max`` [L].

    cfl dx / max(g r_max, v_u + gamma r_max): the r waves move at most cfl cells
    (g r dt/dx <= cfl), and so do h's exchange fronts (speed v_u or gamma r). The
    second bound matters where the layer is thin (g r_max << v_u): without it one
    long step erodes a steep pile as if its rolling layer could carry the grains
    away at once. With nothing rolling and nothing poured (r_max = 0) nothing
    moves: inf.
    """
    if not r_max > 0.0:
        return math.inf
    return cfl * dx / max(g * r_max, vu + gam * r_max)


def _inflow_rms(problem: Problem, inflow, edges: np.ndarray) -> np.ndarray:
    """sqrt of the mean of r0^2 over each interval of ``edges`` [L].

    With v(r) = g r / 2 the wall pours g r0^2 / 2: a boundary value of the RMS of r0
    over each step pours exactly g/2 times the integral of r0^2 (Problem.poured),
    which the mean of r0 does not (its square is smaller by the variance).
    """
    return np.sqrt(_inflow_means(problem, inflow, edges, power=2))


def _load(backend: str):
    if backend == "numpy":
        from . import _reference_models

        return _reference_models
    from . import _kernels_models

    return _kernels_models


def solve_models(
    problem: Problem,
    t_end: float,
    t_eval=None,
    *,
    dx: float | None = None,
    scheme: str = "characteristic",
    cfl: float | None = None,
    inflow: Callable[[np.ndarray], np.ndarray] | None = None,
    n_record: int = 2001,
    backend: str = "numba",
    max_cell_updates: float = MAX_CELL_UPDATES,
) -> Solution:
    """Solve ``problem`` with its model options on [0, t_end] by finite volumes.

    Parameters
    ----------
    problem : Problem
        With ``problem.model`` any :class:`~heapflow.params.Model`.
    t_end : float
        Final time [T], > 0.
    t_eval : array_like, optional
        Sorted output times [T] in [0, t_end]; default 101 equally spaced.
    dx : float, optional
        Cell width [L]; default the layer width (Eq. e8, with v_u -> gamma r0 for
        thin flow) over 40, at most 1/200 of the expected extent. With a far wall
        dx is rounded down so that L / dx is a whole number of cells.
    scheme : {"characteristic", "godunov"}
        "characteristic" (constant v): r shifts one cell per step, dt = dx / v.
        "godunov" (v(r) = g r / 2, chosen automatically for it): upwind flux,
        dt = cfl dx / max(g max r, v_u + gamma max r), chosen afresh for every
        batch of steps; a batch in which erosion pushes g max(r) dt/dx above 1 is
        undone and retried with a shorter step.
    cfl : float, optional
        Godunov only: target of g max(r) dt / dx (and of h's shift per step, in
        cells) in (0, 1], default 0.5.
    inflow : callable, optional
        r0(t) [L], replacing ``problem.inflow``.
    n_record : int
        Equally spaced record times of the foot and h(0, t) (>= 3).
    backend : {"numba", "numpy"}
        Compiled kernels or their NumPy twins.
    max_cell_updates : float
        Ceiling on cells x steps x sub-steps, as in
        :func:`heapflow.grid.solver.solve_grid`.

    Returns
    -------
    Solution
        ``x`` are cell centres (x <= 0; rho = a - x for the cone). ``front`` is
        the foot's x (planar) or its radius rho_f = a - x_f (axisymmetric).
        ``diagnostics['total']`` and ``['poured']`` are areas [L^2] (planar) or
        volumes 2 pi int rho (h + r) d rho [L^3] (axisymmetric).

    Raises
    ------
    ValueError
        For a scheme or option that does not fit the model.
    """
    model = problem.model
    t_end, te = _check_times(t_end, t_eval)
    linear = model.velocity == "linear"
    if not isinstance(scheme, str) or scheme not in MODEL_SCHEMES:
        raise ValueError(
            f"scheme = {scheme!r}; the model options (Model = {model!r}) support "
            "'characteristic' (constant v) and 'godunov' (v(r) = g r / 2) only"
        )
    if linear:
        scheme = "godunov"
    elif scheme == "godunov":
        raise ValueError(
            "scheme = 'godunov' is for Model(velocity='linear'); a constant v uses "
            "'characteristic'"
        )
    if scheme == "characteristic":
        if cfl is not None and cfl != 1.0:
            raise ValueError(
                f"cfl = {cfl!r}; scheme 'characteristic' takes no cfl (dt = dx/v)"
            )
        cfl = 1.0
    else:
        cfl = 0.5 if cfl is None else _check_positive("cfl", cfl, "0 < cfl <= 1")
        if cfl > 1.0:
            raise ValueError(f"cfl = {cfl!r}; scheme 'godunov' needs 0 < cfl <= 1")
    if inflow is not None and not callable(inflow):
        raise ValueError(f"inflow = {inflow!r}; a callable t -> r0(t) is required")
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend = {backend!r}; allowed: 'numba', 'numpy'")
    n_record = check_n_record(n_record)
    max_cell_updates = _check_positive(
        "max_cell_updates", max_cell_updates, "a ceiling > 0 on cells x steps"
    )
    if te is None:
        te = np.linspace(0.0, t_end, 101)

    mat = problem.material
    v, th = mat.v, mat.theta_f
    thin = model.exchange == "thin"
    vu, gam = (0.0, float(model.gamma)) if thin else (mat.v_u, 0.0)
    g = float(model.g) if linear else 0.0
    a = model.feed_radius  # None for planar
    wall_l = model.far_wall
    wall = 0 if wall_l is None else 1

    probe = np.linspace(0.0, t_end, 257)
    r_probe = (
        _call_inflow(inflow, probe)
        if inflow is not None
        else problem.inflow.thickness(probe)
    )
    r_scale = float(np.max(r_probe))
    r_mean = float(np.mean(r_probe))
    speed = 0.5 * g * max(r_scale, 1e-300) if linear else v  # front speed bound
    extent0 = _initial_extent(problem)
    if wall_l is not None:
        if extent0 > wall_l:
            raise ValueError(
                f"the initial pile reaches x = {-extent0!r}, beyond the far wall at "
                f"x = {-wall_l!r}"
            )
        length = wall_l
    else:
        flux = 0.5 * g * r_mean**2 if linear else v * r_mean
        mass = problem.initial_mass() + flux * t_end
        slope = deposit_slope(mat) if not thin else 0.5 * th
        if a is None:
            reach = math.sqrt(2.0 * mass / slope)
        else:
            reach = (6.0 * a * mass / slope) ** (1.0 / 3.0)
        length = extent0 + min(speed * t_end, 1.5 * reach)
    # Short inflow pulses (as in solver.solve_grid): resolved by the default dx of
    # the characteristic scheme, warned about where a given dx cannot. The
    # Godunov scheme (v(r)) is not covered: its packets move at g r / 2.
    pulses = []
    if inflow is None and scheme == "characteristic":
        total = problem.initial_mass() / v + float(problem.inflow.cumulative(t_end))
        pulses = inflow_pulses(problem.inflow, t_end, total)
    default_dx = dx is None
    if default_dx:
        guesses = [max(length, 1e-12) / 200.0]
        if r_scale > 0.0:
            eff = mat if not thin else type(mat)(v=v, v_u=gam * r_scale, theta_f=th)
            guesses.append(layer_width(eff, r_scale) / 40.0)
        if pulses:
            guesses.append(pulse_dx(pulses, v, "characteristic", t_end))
        dx = min(guesses)
    else:
        dx = _check_positive("dx", dx, "the cell width must be finite and > 0")
    if pulses:
        warn_unresolved(
            pulses, dx, v, "characteristic", t_end, default_dx, max_cell_updates, 5
        )
    dx_given = dx
    if wall_l is not None:
        n_cells = max(2, math.ceil(wall_l / dx - 1e-9))
        dx = wall_l / n_cells
    else:
        n_cells = max(math.ceil(length / dx) + _GUARD, 2 * _GUARD)
    # The Godunov step follows max(r) (and h's uphill speed, _godunov_dt); the
    # inflow's largest r0, or the initial layer's, bounds it at first.
    char = scheme == "characteristic"
    if char:
        dt_est = dx / v
        if thin:  # h_substeps picks k from the fastest cell, gamma r dt/dx / 0.8
            substeps = min(_K_CAP, max(1, math.ceil(gam * r_scale / v / _S_MAX)))
        else:
            substeps = char_substeps(vu / v)
    else:
        rolling0 = problem.initial_rolling()
        r_top = max(r_scale, float(np.max(rolling0[1])) if rolling0 else 0.0)
        dt_est = min(_godunov_dt(r_top, g, vu, gam, cfl, dx), t_end)
        substeps = max(1, math.ceil(cfl / _S_MAX))
    check_grid_size(
        dx=dx_given,
        default_dx=default_dx,
        length=length,
        n_cells=n_cells,
        t_end=t_end,
        dt=dt_est,
        substeps=substeps,
        n_out=te.size,
        max_cell_updates=max_cell_updates,
    )

    kern = _load(backend)
    t0_cpu, t0_wall = time.process_time(), time.perf_counter()
    faces = dx * np.arange(-n_cells, 1, dtype=float)
    h = _cell_means(problem, faces)
    r = _rolling_means(problem, faces)
    wc, wf = model_weights(n_cells, dx, a)
    # 2 pi per radian for the cone: totals are volumes.
    scale = dx * (2.0 * math.pi if a is not None else 1.0)
    mass0 = float(np.dot(wc[:-1], h + r) * scale)
    if a is None:  # planar: Problem.initial_mass is the pile's area
        check_initial_mass(problem, mass0)
    wall_w = float(wf[-1]) * (2.0 * math.pi if a is not None else 1.0)
    work = [np.empty(n_cells) for _ in range(3)]
    k_thick = 0 if thin else char_substeps(vu / v)

    stops = np.unique(np.concatenate((te, np.linspace(0.0, t_end, n_record))))
    te_set = {float(s) for s in te}
    out_r, out_h, out_n = [], [], []
    rec_t, rec_front, rec_wall = [], [], []
    poured = 0.0
    total_steps = 0
    grown = 0

    def front_of(rr, hh) -> float:
        xf = foot(_centres(rr.size, dx), rr + hh)
        return xf if a is None else a - xf

    def record(t_now, rr, hh):
        rec_t.append(t_now)
        rec_front.append(front_of(rr, hh))
        rec_wall.append(float(wall_extrapolate(hh)))

    def output(t_now, rr, hh, poured_now):
        out_r.append(rr.copy())
        out_h.append(hh.copy())
        out_n.append((t_now, poured_now))

    def grow(rr, hh, dt_chunk, spd):
        nonlocal wc, wf, work, grown
        if wall:
            return rr, hh
        reach = spd * dt_chunk / dx + 1 + _GUARD
        first = np.flatnonzero((rr + hh) > 0.0)
        lead = int(first[0]) if first.size else rr.size
        if lead < reach:
            add = max(rr.size, math.ceil(reach - lead) + _GUARD)
            rr = np.concatenate((np.zeros(add), rr))
            hh = np.concatenate((np.zeros(add), hh))
            wc, wf = model_weights(rr.size, dx, a)
            work = [np.empty(rr.size) for _ in range(3)]
            grown += 1
        return rr, hh

    def godunov_chunk(rr, hh, t0, t1):
        """March the Godunov scheme from t0 to t1 in batches of equal steps.

        Each batch takes its dt from the state it starts from (_godunov_dt); the
        kernel reports the largest g max(r) dt/dx the steps started from, and a
        batch in which erosion thickened the layer beyond 1 (the bound for r >= 0
        without clipping) is undone and retried with a shorter step. So the steps
        do not depend on how far apart the record and output times are.
        """
        nonlocal poured, total_steps, rejected
        t_now, cap, tries = t0, math.inf, 0
        while t1 - t_now > 1e-13 * t_end:
            span = t1 - t_now
            probe_in = _inflow_means(problem, inflow, np.linspace(t_now, t1, 9))
            r_max = max(float(rr.max()) if rr.size else 0.0, float(probe_in.max()))
            dt = min(_godunov_dt(r_max, g, vu, gam, cfl, dx), cap, span)
            n_steps = max(1, math.ceil(span / dt * (1.0 - 1e-12)))
            batch = min(n_steps, _BATCH)
            dt = span / n_steps
            t_stop = t1 if batch == n_steps else t_now + batch * dt
            # With g max(r) dt/dx <= 1 (checked below) nothing moves more than one
            # cell per step: grow the grid by the batch's reach.
            rr, hh = grow(rr, hh, batch * dx, 1.0)
            edges = t_now + dt * np.arange(batch + 1)
            edges[-1] = t_stop
            r_in = _inflow_rms(problem, inflow, edges)
            r_save, h_save = rr.copy(), hh.copy()
            courant = kern.model_flux_advance(
                rr, hh, r_in, dt / dx, g, vu, gam, th * dx, wc, wf, wall, *work
            )
            if not courant <= 1.0:
                rr[:], hh[:] = r_save, h_save
                rejected += 1
                tries += 1
                if tries > _MAX_RETRIES:
                    raise ValueError(
                        f"at t = {t_now!r} the rolling layer keeps outgrowing the "
                        f"step (g max(r) dt/dx = {courant:.3g} > 1 even with dt = "
                        f"{dt:.3g}); the state blew up: check the initial pile "
                        "and the inflow"
                    )
                shrink = cfl / courant if math.isfinite(courant) else 0.125
                cap = dt * min(0.5, shrink)
                continue
            tries = 0
            cap = 2.0 * cap
            poured += wall_w * dt * float(np.sum(0.5 * g * r_in * r_in))
            total_steps += batch
            t_now = float(t_stop)
        return rr, hh

    rejected = 0
    record(0.0, r, h)
    if 0.0 in te_set:
        output(0.0, r, h, 0.0)
    t_step = 0.0
    dt_full = dx / v
    for t_next in stops[stops > 0.0]:
        if scheme == "characteristic":
            r, h = grow(r, h, t_next - t_step, v)
            n_full = math.floor((t_next - t_step) / dt_full * (1.0 + 1e-12))
            if n_full > 0:
                edges = t_step + dt_full * np.arange(n_full + 1)
                r_in = _inflow_means(problem, inflow, edges)
                kern.model_char_advance(
                    r, h, r_in, v, vu, gam, th * dx, k_thick, wc, wall, *work
                )
                poured += wall_w * v * dt_full * float(r_in.sum())
                total_steps += n_full
                t_step = float(edges[-1])
            rest = t_next - t_step
            rr, hh, extra = r, h, 0.0
            if rest > 1e-12 * dt_full:
                frac = v * rest / dx
                r_in1 = _inflow_means(problem, inflow, np.array([t_step, t_next]))
                rr, hh = np.empty(r.size), np.empty(r.size)
                k1 = 0 if thin else char_substeps(frac * vu / v)
                kern.model_char_step(
                    r, h, float(r_in1[0]), frac, v, vu, gam, th * dx, k1, wc, wall,
                    rr, hh, work[2],
                )  # fmt: skip
                extra = wall_w * v * rest * float(r_in1[0])
        elif t_next - t_step > 1e-13 * t_end:
            r, h = godunov_chunk(r, h, t_step, float(t_next))
            t_step = float(t_next)
            rr, hh, extra = r, h, 0.0
        else:
            rr, hh, extra = r, h, 0.0
        t_now = float(t_next)
        record(t_now, rr, hh)
        if t_now in te_set:
            output(t_now, rr, hh, poured + extra)

    cpu = time.process_time() - t0_cpu
    wall_s = time.perf_counter() - t0_wall
    n_final = r.size
    x = _centres(n_final, dx)
    wc, _ = model_weights(n_final, dx, a)
    R, H = pad_outputs(out_r, out_h, n_final)
    t_out = np.array([s for s, _ in out_n])
    total = (R + H) @ wc[:-1] * scale
    poured_out = mass0 + np.array([b for _, b in out_n])
    front = np.array([front_of(R[j], H[j]) for j in range(t_out.size)])
    record = run_record(
        dx=dx,
        scheme=scheme,
        cfl=cfl,
        n_record=n_record,
        backend=backend,
        inflow=inflow,
        steps=total_steps,
        cells=n_final,
        cpu=cpu,
        wall=wall_s,
        grown=grown,
        dt_max=dt_full if scheme == "characteristic" else float("nan"),
        h_substeps=k_thick if char and not thin else None,
    )
    record["options"]["model"] = repr(model)
    if scheme == "godunov":
        record["stats"]["rejected_batches"] = rejected
    return assemble_solution(
        problem,
        x=x,
        t_out=t_out,
        R=R,
        H=H,
        front=front,
        total=total,
        poured=poured_out,
        records=(rec_t, rec_front, rec_wall),
        **record,
        message=f"grid solver ({scheme}, {model!r}) reached t_end = {t_end!r}",
        inflow=inflow,
    )
