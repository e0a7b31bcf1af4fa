"""The bound: the best any controller could do on one known road with given hardware, and the ladder of
controllers scored beside it (:func:`optimal_bound`); docs/method.md "The bound".

On one road realization known in advance and a window of N steps, CasADi and Ipopt find the corner forces
that minimise the mean square of the Wk-weighted seat acceleration, subject to

* the car's dynamics discretised as the time engines do (average-acceleration Newmark on z, ż, z̈);
* the Wk filter as linear equalities: its first-order-hold sections at the window's dt
  (:func:`workbench.comfort.wk_sos`), each in the direct form II transposed of ``scipy.signal.sosfilt``,
  started at rest;
* the initial state: the passive design's state at the window's start (its periodic state);
* the stroke limit |f_i(t)| ≤ the passive design's largest |f_i| on the window, and the road-holding
  limit (1/4N) Σ_t Σ_i (ΔF_t,i/G_i)² ≤ the passive design's quadratic mean of the load factors, squared;
* the hardware: ``semi-active``, F_i = c_i(t) v_i(t) with c_min ≤ c_i ≤ c_max (bilinear, nonconvex:
  solved from the passive car's history; a second start from the tuned skyhook reached the same optimum,
  1.4e-4 apart, at twice the cost: x_R, class C at 20 m/s, seed 1, 10 s), or
  ``active``, |F_i| ≤ f_max (a convex problem). F replaces the corner damper: S = k f + F.

Every entry of the ladder (the passive design, each semi-active law at its defaults on the same damper
range, the LQR, a skyhook and an LQR tuned by a small sweep to the best F1 within the limits, both
bounds) is scored by the same measures on the same window: F1 the RMS of that Wk
realisation of the seat acceleration (m/s²), F2 the quadratic mean of the four wheels' RMS dynamic load
factors, F3 the largest |f_i| (mm). The window's F1 differs from a study's (which interpolates the record
to 800 Hz before weighting, :func:`workbench.comfort.wk_filter`) by the first-order hold's attenuation of
the upper Wk band; within the ladder it is one measure.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from workbench.control import LQR, ADD, Controller, Groundhook, Hybrid, OnOff, SemiActive, Skyhook
from workbench.errors import InputError, require_positive
from workbench.model import check_linear, corner_elements, system_matrices
from workbench.road import Road
from workbench.vehicle import Design, Vehicle

__all__ = ["BoundSolution", "BoundResult", "optimal_bound", "score_window", "MODES", "WINDOW"]

#: The bound's hardware modes.
MODES = ("semi-active", "active")
#: The default window, s.
WINDOW = 10.0
#: Ipopt's settings: exact Hessians, MUMPS, a tight tolerance (the ladder compares to 1e-3).
#: Ipopt's settings: MUMPS with the AMF ordering (2; AMD and QAMD took 1.5× as long, PORD 3.5×).
IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-9, "ipopt.max_iter": 3000,
         "ipopt.mumps_pivot_order": 2, "expand": True}
#: Each mode's barrier update: the adaptive one for the semi-active bound (193 iterations and 34 s against 260 and
#: 50 s with the monotone one; x_R, class C at 20 m/s, seed 1, 10 s); the monotone one for the convex active bound
#: (26 s either way, where the adaptive one ended at Ipopt's acceptable level on a 1 s window of seed 2).
MU_STRATEGY = {"semi-active": "adaptive", "active": "monotone"}
FORCE_SCALE = 1000.0  # the problem's forces in kN, its damping coefficients in kN s/m


@dataclass(frozen=True)
class Window:
    """One road window: its inputs r, ṙ (4, N), dt, the start (16,) and the car's matrices."""

    r: np.ndarray
    rd: np.ndarray
    dt: float
    start: np.ndarray
    system: object
    vehicle: Vehicle
    design: Design
    speed: float

    @property
    def n(self) -> int:
        return self.r.shape[-1]


def score_window(window: Window, zddot_seat: np.ndarray, stroke: np.ndarray, tyre: np.ndarray) -> tuple:
    """(F1 m/s², F2, F3 mm) of one history on the window (module docstring): seat z̈ (N,), strokes (4, N),
    dynamic tyre forces (4, N)."""
    import scipy.signal

    from workbench.comfort import wk_sos
    weighted = scipy.signal.sosfilt(wk_sos(window.dt), zddot_seat)
    G = window.system.static_load[0][:, None]
    return (float(np.sqrt(np.mean(weighted**2))), float(np.sqrt(np.mean((tyre / G) ** 2))),
            1000.0 * float(np.abs(stroke).max()))


@dataclass(frozen=True)
class BoundSolution:
    """One bound: its mode, measures, Ipopt's status and cost, and its histories on the window."""

    mode: str
    F1: float
    F2: float
    F3: float
    status: str
    iterations: int
    seconds: float
    force: np.ndarray = field(repr=False)  # (4, N), N: each corner's force replacing the damper
    stroke_rate: np.ndarray = field(repr=False)  # (4, N), m/s
    seat_acceleration: np.ndarray = field(repr=False)  # (N,), m/s²

    def to_dict(self) -> dict:
        return {"mode": self.mode, "F1": self.F1, "F2": self.F2, "F3": self.F3, "status": self.status,
                "iterations": self.iterations, "seconds": self.seconds}


@dataclass(frozen=True)
class BoundResult:
    """:func:`optimal_bound`'s answer: the bounds, the ladder {name, F1, F2, F3, within_limits} and the
    histories of each entry on the window (for the figures of notebook 07)."""

    bounds: tuple[BoundSolution, ...]
    ladder: tuple[dict, ...]
    limits: dict
    window: dict
    histories: dict = field(repr=False)  # name -> {"seat", "force", "stroke_rate"} arrays

    def objectives(self) -> np.ndarray:
        """(entries, 3): F1, F2, F3 of the ladder, in its order."""
        return np.array([[e["F1"], e["F2"], e["F3"]] for e in self.ladder])

    def caption(self) -> str:
        w = self.window
        return (f"The bound on {w['road']} at {w['speed']:g} m/s, seed {w['seed']}, a {w['duration']:g} s window at "
                f"dt {w['dt']:g} s; limits: stroke {self.limits['stroke_mm']:.4g} mm, road holding "
                f"{self.limits['road_holding']:.4g}")

    def to_dict(self) -> dict:
        return {"bound": [b.to_dict() for b in self.bounds], "ladder": [dict(e) for e in self.ladder],
                "limits": dict(self.limits), "window": dict(self.window),
                "units": {"F1": "m/s²", "F2": "1", "F3": "mm", "seconds": "s"}}

    def to_frame(self):
        """The ladder as a DataFrame indexed by entry name (F1 m/s², F2, F3 mm, within_limits, F1's change
        from the passive design %)."""
        import pandas as pd
        frame = pd.DataFrame([{k: v for k, v in e.items() if k not in ("name", "controller")} for e in self.ladder],
                             index=pd.Index([e["name"] for e in self.ladder], name="entry"))
        frame["F1 change (%)"] = 100.0 * (frame["F1"] / frame["F1"].iloc[0] - 1.0)
        frame.attrs = {"units": {"F1": "m/s²", "F2": "1", "F3": "mm", "F1 change (%)": "%"},
                       "caption": self.caption()}
        return frame

    def _repr_html_(self) -> str:
        from workbench.results import frame_html
        return frame_html(self.to_frame(), self.caption())

    def plot(self, fig=None):
        """The ladder's F1 as bars, each entry's within-limits mark (:func:`workbench.plotting.ladder_figure`)."""
        from workbench import plotting
        return plotting.ladder_figure(self, fig=fig)


def road_window(design: Design, vehicle: Vehicle, road: Road, seed: int, realization: int, duration: float,
                profile=None) -> Window:
    """The window's inputs and start: the first ``duration`` seconds of realization ``realization`` of
    seed ``seed``, from the passive design's periodic state (or of a measured ``profile``, from rest)."""
    from workbench.compiled import prepare_batch
    n = int(round(duration / road.dt)) + 1
    if profile is not None:
        r, rd = profile.displacement[0], profile.velocity[0]
        start = np.zeros(16)
    else:
        if duration > road.duration:
            raise InputError("duration", duration, f"at most the road's duration, {road.duration:g} s")
        _, _, _, _, _, r, rd, s0, _ = prepare_batch(design, road, vehicle, seed, [realization], "periodic")
        r, rd, start = r[0], rd[0], s0[0, 0]
    if r.shape[-1] < n:
        raise InputError("duration", duration, f"at most the profile's {(r.shape[-1] - 1) * road.dt:g} s")
    return Window(np.ascontiguousarray(r[:, :n]), np.ascontiguousarray(rd[:, :n]), road.dt, start,
                  system_matrices(design, vehicle), vehicle, design, road.speed)


def simulate_window(window: Window, controller: Controller | None) -> dict:
    """One ladder entry on the window: the Newton stepper (the time engines' recurrence) with ``controller``;
    its histories and scores."""
    from workbench.controlled import control_arrays
    from workbench.nonlinear import step_newton
    system, speed = window.system, window.speed
    controls = None if controller is None else control_arrays(controller, system, window.vehicle, window.dt, speed)
    out = step_newton(system, window.vehicle, window.r[None], window.rd[None], window.dt, window.start[None, None, :8],
                      window.start[None, None, 8:], None, records=True, accelerations=False, controls=controls)
    rec = out.records
    stroke = system.stroke[0] @ rec.z[0, 0]
    rate = system.stroke[0] @ rec.zdot[0, 0]
    # the corner force replacing the damper: the semi-active damper's, or the design's damper and an actuator
    damper = 0.0 if controller is not None and controller.semi_active else \
        corner_elements(system, window.vehicle)[4][0][:, None] * rate
    force = damper + (0.0 if rec.force is None else rec.force[0, 0])
    F1, F2, F3 = score_window(window, rec.zddot[0, 0, 0], stroke, rec.tyre[0, 0])
    return {"F1": F1, "F2": F2, "F3": F3, "seat": rec.zddot[0, 0, 0], "force": force, "stroke_rate": rate,
            "z": rec.z[0, 0], "zdot": rec.zdot[0, 0], "zddot": rec.zddot[0, 0]}


def _free_damping(window: Window) -> np.ndarray:
    """C (8, 8) without the corner dampers: the controlled force replaces them."""
    c = corner_elements(window.system, window.vehicle)[4][0]
    S = window.system.stroke[0]
    return window.system.C[0] - S.T @ np.diag(c) @ S


def _problem(window: Window, mode: str, lo: np.ndarray, hi: np.ndarray, f_max: float, stroke_limit: float,
             holding_limit: float, reference: float):
    """The bound's NLP (module docstring) as CasADi expressions: ``(x, f, g, lbg, ubg, lbx, ubx, pack)``, with
    ``pack(z, ż, z̈, control)`` the variable vector of a history (its Wk states filled in)."""
    import casadi as ca

    from workbench.comfort import wk_sos
    sys, N, dt = window.system, window.n, window.dt
    M, C, K, Bd, Bv, S = (np.asarray(a[0]) for a in (sys.M, sys.C, sys.K, sys.B_disp, sys.B_vel, sys.stroke))
    C_free = _free_damping(window)
    Z, V, U = ca.MX.sym("z", 8, N), ca.MX.sym("v", 8, N), ca.MX.sym("u", 4, N)
    rate = ca.mtimes(ca.DM(S), V)
    F = FORCE_SCALE * (U * rate if mode == "semi-active" else U)
    # The semi-active bound takes z̈ from the equation of motion (M is diagonal), an expression, not variables: the
    # KKT system's blocks per step are smaller (34 s against 73 s, x_R, class C at 20 m/s, seed 1, 10 s). The
    # convex active bound keeps z̈ as variables and the equation as constraints: with z̈ eliminated, Ipopt ended
    # at its acceptable level, 1 % above the optimum, on two of five 1 s windows.
    eliminate = mode == "semi-active"
    A = (ca.mtimes(ca.DM(np.diag(1.0 / np.diag(M))), ca.DM(Bd @ window.r + Bv @ window.rd)
                   - ca.mtimes(ca.DM(C_free), V) - ca.mtimes(ca.DM(K), Z) - ca.mtimes(ca.DM(S.T), F))
         if eliminate else ca.MX.sym("a", 8, N))
    sos = wk_sos(dt)
    states = [ca.MX.sym(f"w{j}", 2, N) for j in range(len(sos))]
    g, lbg, ubg = [], [], []

    def equal(expr):
        g.append(ca.vec(expr))
        lbg.append(np.zeros(expr.numel()))
        ubg.append(np.zeros(expr.numel()))
    if not eliminate:
        equal((ca.mtimes(ca.DM(M), A) + ca.mtimes(ca.DM(C_free), V) + ca.mtimes(ca.DM(K), Z) - ca.DM(Bd @ window.r)
               - ca.DM(Bv @ window.rd) + ca.mtimes(ca.DM(S.T), F)) / FORCE_SCALE)  # in kN
    equal(Z[:, 1:] - Z[:, :-1] - dt * V[:, :-1] - dt * dt / 4 * (A[:, :-1] + A[:, 1:]))
    equal(V[:, 1:] - V[:, :-1] - dt / 2 * (A[:, :-1] + A[:, 1:]))
    u = A[0, :]
    for (b0, b1, b2, _, a1, a2), w in zip(sos, states):  # direct form II transposed, from rest
        y = w[0, :] + b0 * u
        equal(w[:, 0])
        equal(w[0, 1:] - (b1 * u[:-1] - a1 * y[:-1] + w[1, :-1]))
        equal(w[1, 1:] - (b2 * u[:-1] - a2 * y[:-1]))
        u = y
    # ~1 at the passive design (Ipopt's tolerances are relative to 1), with a curvature of 1e-8 per (kN)² on the
    # controls, which the seat's weighted acceleration leaves flat in places (Ipopt's inertia test then needs no
    # regularization); it moves the optimum by about 1e-8 relative, far below the ladder's 1e-3
    objective = ca.sumsqr(u) / N / reference**2 + 1e-8 * ca.sumsqr(U) / (4 * N)
    g.append(ca.vec(ca.mtimes(ca.DM(S / stroke_limit), Z)))  # in units of the limit
    lbg.append(np.full(4 * N, -1.0))
    ubg.append(np.full(4 * N, 1.0))
    kt, ct = window.vehicle.tyre_stiffness, window.vehicle.tyre_damping
    G = sys.static_load[0][:, None]
    T = (kt * (ca.DM(window.r) - Z[4:, :]) + ct * (ca.DM(window.rd) - V[4:, :])) / ca.DM(np.repeat(G, N, axis=1))
    # the road-holding limit as a running sum e_k = e_(k−1) + Σ_i (ΔF_t,ik/G_i)² / (4N lim²), e_N ≤ 1: a chain of
    # local constraints, not one dense row (which MUMPS's ordering turns into a dense factor)
    e = ca.MX.sym("e", 1, N)
    step = ca.sum1(T**2) / (4 * N * holding_limit**2)
    equal(e[0] - step[0])
    equal(e[1:] - e[:-1] - step[1:])
    g.append(e[-1])
    lbg.append([-np.inf])
    ubg.append([1.0])
    kept = (Z, V) if eliminate else (Z, V, A)
    x = ca.vertcat(*(ca.vec(v) for v in (*kept, *states, e, U)))
    n_free = 8 * len(kept) * N + 2 * len(sos) * N + N
    if mode == "semi-active":
        ulo, uhi = np.repeat(lo[:, None], N, axis=1) / FORCE_SCALE, np.repeat(hi[:, None], N, axis=1) / FORCE_SCALE
    else:
        ulo, uhi = np.full((4, N), -f_max / FORCE_SCALE), np.full((4, N), f_max / FORCE_SCALE)
    lbx = np.concatenate([np.full(n_free, -np.inf), ulo.ravel(order="F")])
    ubx = np.concatenate([np.full(n_free, np.inf), uhi.ravel(order="F")])
    for first, value in ((0, window.start[:8]), (8 * N, window.start[8:])):  # the start: fixed variables
        lbx[first:first + 8] = ubx[first:first + 8] = value

    def pack(z, zdot, zddot, control):
        parts, signal = ([z, zdot] if eliminate else [z, zdot, zddot]), zddot[0]
        for section in sos:  # the filter's states, as sosfilt's recurrence runs
            w = np.zeros((2, N))
            b0, b1, b2, _, a1, a2 = section
            y = np.empty(N)
            for k in range(N):
                y[k] = w[0, k] + b0 * signal[k]
                if k + 1 < N:
                    w[0, k + 1] = b1 * signal[k] - a1 * y[k] + w[1, k]
                    w[1, k + 1] = b2 * signal[k] - a2 * y[k]
            parts.append(w)
            signal = y
        kt, ct = window.vehicle.tyre_stiffness, window.vehicle.tyre_damping
        tyre = (kt * (window.r - z[4:]) + ct * (window.rd - zdot[4:])) / G
        parts.append(np.cumsum((tyre**2).sum(axis=0)) / (4 * N * holding_limit**2))
        parts.append(control / FORCE_SCALE)
        return np.concatenate([p.ravel(order="F") for p in parts])
    return x, objective, ca.vertcat(*g), np.concatenate(lbg), np.concatenate(ubg), lbx, ubx, pack


def solve_bound(window: Window, mode: str, lo: np.ndarray, hi: np.ndarray, f_max: float, stroke_limit: float,
                holding_limit: float, starts: list[dict]) -> BoundSolution:
    """Ipopt on the bound's NLP from each history of ``starts`` (their z, ż, z̈ and forces); the best
    solution found, scored by :func:`score_window` on its own trajectory."""
    import casadi as ca
    t0 = time.perf_counter()
    x, f, g, lbg, ubg, lbx, ubx, pack = _problem(window, mode, lo, hi, f_max, stroke_limit, holding_limit,
                                                 starts[0]["F1"])
    solver = ca.nlpsol("bound", "ipopt", {"x": x, "f": f, "g": g}, {**IPOPT, "ipopt.mu_strategy": MU_STRATEGY[mode]})
    N, S = window.n, window.system.stroke[0]
    best, iterations = None, 0
    for start in starts:
        rate = S @ start["zdot"]
        control = (np.clip(np.divide(start["force"], rate, out=np.repeat(lo[:, None], N, 1), where=rate != 0),
                           lo[:, None], hi[:, None]) if mode == "semi-active"
                   else np.clip(start["force"], -f_max, f_max))
        sol = solver(x0=pack(start["z"], start["zdot"], start["zddot"], control), lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        iterations += int(stats.get("iter_count", 0))
        value = float(sol["f"])
        if best is None or (stats["success"] and (not best[2]["success"] or value < best[1])):
            best = (np.asarray(sol["x"]).ravel(), value, stats)
    xs, _, stats = best
    z, zdot = (xs[k * 8 * N:(k + 1) * 8 * N].reshape(8, N, order="F") for k in range(2))
    control = xs[-4 * N:].reshape(4, N, order="F") * FORCE_SCALE
    rate = S @ zdot
    force = control * rate if mode == "semi-active" else control
    sys = window.system
    zddot = np.linalg.solve(sys.M[0], sys.B_disp[0] @ window.r + sys.B_vel[0] @ window.rd - _free_damping(window) @ zdot
                            - sys.K[0] @ z - S.T @ force)
    kt, ct = window.vehicle.tyre_stiffness, window.vehicle.tyre_damping
    tyre = kt * (window.r - z[4:]) + ct * (window.rd - zdot[4:])
    F1, F2, F3 = score_window(window, zddot[0], S @ z, tyre)
    return BoundSolution(mode, F1, F2, F3, str(stats["return_status"]), iterations, time.perf_counter() - t0,
                         force, rate, zddot[0])


#: The semi-active laws of the ladder, each at its defaults on the bound's damper range.
LADDER_LAWS = (Skyhook, OnOff, Groundhook, Hybrid, ADD)

#: The small sweeps of the tuned entries: the skyhook's c_sky (N s/m), and the floor and the ceiling it
#: commands, each a share of the way from the design's own damping to the damper's c_min or c_max (share
#: 0 at both: the passive design itself, so that the tuned skyhook is never worse than it); and the LQR's
#: weights tyre × stroke × force at its f_max.
SKYHOOK_SWEEP = tuple(float(c) for c in np.geomspace(250.0, 16000.0, 13))
SKYHOOK_SHARES = (0.0, 0.5, 1.0)
LQR_SWEEP = tuple((t, s, f) for t in (1.0, 10.0, 100.0, 1000.0) for s in (0.1, 1.0, 10.0, 100.0)
                  for f in (0.01, 0.1, 1.0))


def tuned_entries(window: Window, skyhook: Skyhook, lqr: LQR, within) -> dict:
    """The ladder's tuned entries: of the skyhook over :data:`SKYHOOK_SWEEP` and the ranges of
    :data:`SKYHOOK_SHARES`, and of the LQR over
    :data:`LQR_SWEEP`, the lowest F1 that meets the limits (``within``), each with its controller; an entry
    none of whose sweep meets them is left out."""
    out = {}
    own = np.array([window.design.c_front, window.design.c_rear])
    low, high = (np.array([skyhook.damping_range(a)[j] for a in ("front", "rear")]) for j in (0, 1))
    ranges = [{"c_min_front": f[0], "c_min_rear": f[1], "c_max_front": c[0], "c_max_rear": c[1]}
              for f in (own + a * (np.minimum(low, own) - own) for a in SKYHOOK_SHARES)
              for c in (own + b * (np.maximum(high, own) - own) for b in SKYHOOK_SHARES)]
    candidates = {"skyhook (tuned)": [skyhook.replace(c_sky=c, **{k: float(v) for k, v in r.items()})
                                      for r in ranges for c in SKYHOOK_SWEEP],
                  "lqr (tuned)": [lqr.replace(tyre=t, stroke=s, force=f) for t, s, f in LQR_SWEEP]}
    for name, controllers in candidates.items():
        runs = [{**simulate_window(window, c), "controller": c.to_dict()} for c in controllers]
        ok = [r for r in runs if within(r)]
        if ok:
            out[name] = min(ok, key=lambda r: r["F1"])
    return out


def optimal_bound(design: Design | None = None, *, vehicle: Vehicle | None = None, road: Road | None = None,
                  seed: int = 1, realization: int = 0, duration: float = WINDOW, dt: float | None = None,
                  damper: SemiActive | None = None, f_max: float = 3000.0, lqr: LQR | None = None,
                  modes: tuple[str, ...] = MODES, stroke_limit: float | None = None,
                  holding_limit: float | None = None, profile=None) -> BoundResult:
    """The best any controller could do with the design's springs on one known road, and the ladder.

    Parameters
    ----------
    design, vehicle, road : the passive car and the road (defaults: x_R, the paper's car and road); the
        vehicle must be linear (the bound's dynamics are the linear car's)
    seed, realization : the road realization, known in advance (or a measured ``profile``, from rest)
    duration, dt : the window, s (default 10 s at the road's dt)
    damper : SemiActive; the damper range of the semi-active bound and of the ladder's laws (default
        :class:`Skyhook`'s, 500-5000 N s/m)
    f_max : N; the active bound's force limit (the force replaces the damper) and the LQR's saturation
    lqr : LQR; the ladder's active law (default :class:`LQR` with ``f_max``)
    modes : the bounds to solve, of :data:`MODES`
    stroke_limit, holding_limit : m and 1; default the passive design's own on the window
    """
    design, vehicle, road = design or Design(), vehicle or Vehicle(), road or Road()
    check_linear(vehicle, "the bound")
    if dt is not None:
        road = road.replace(dt=require_positive("dt", dt))
    require_positive("duration", duration)
    damper = damper or Skyhook()
    if not isinstance(damper, SemiActive):
        raise InputError("damper", damper, "a semi-active law (its c_min, c_max and tau are the damper's)")
    for mode in modes:
        if mode not in MODES:
            raise InputError("mode", mode, "one of " + ", ".join(MODES))
    f_max = require_positive("f_max", f_max)
    window = road_window(design, vehicle, road, seed, realization, duration, profile)
    hardware = {n: getattr(damper, n) for n in ("c_min", "c_max", "c_min_front", "c_min_rear", "c_max_front",
                                                "c_max_rear", "tau")}
    runs = {"passive": simulate_window(window, None)}
    for law in LADDER_LAWS:
        runs[law.law] = simulate_window(window, law(**hardware))
    runs["lqr"] = simulate_window(window, lqr or LQR(f_max=f_max))
    passive = runs["passive"]
    limits = {"stroke_mm": passive["F3"] if stroke_limit is None else 1000.0 * require_positive("stroke_limit",
                                                                                               stroke_limit),
              "road_holding": passive["F2"] if holding_limit is None else require_positive("holding_limit",
                                                                                        holding_limit)}

    def within(entry) -> bool:  # the limits, to the solver's feasibility tolerance
        return entry["F3"] <= limits["stroke_mm"] * (1 + 1e-6) and entry["F2"] <= limits["road_holding"] * (1 + 1e-6)
    runs.update(tuned_entries(window, Skyhook(**hardware), lqr or LQR(f_max=f_max), within))
    rows = np.array([damper.damping_range(a) for a in ("front", "front", "rear", "rear")])
    bounds = []
    for mode in modes:
        bounds.append(solve_bound(window, mode, rows[:, 0], rows[:, 1], f_max, limits["stroke_mm"] / 1000.0,
                                  limits["road_holding"], [passive]))
    ladder = [{"name": name, "F1": e["F1"], "F2": e["F2"], "F3": e["F3"], "within_limits": within(e),
               **({"controller": e["controller"]} if "controller" in e else {})} for name, e in runs.items()]
    histories = {name: {"seat": e["seat"], "force": e["force"], "stroke_rate": e["stroke_rate"]}
                 for name, e in runs.items()}
    for b in bounds:
        entry = {"F1": b.F1, "F2": b.F2, "F3": b.F3}
        ladder.append({"name": f"{b.mode} bound", **entry, "within_limits": within(entry)})
        histories[f"{b.mode} bound"] = {"seat": b.seat_acceleration, "force": b.force, "stroke_rate": b.stroke_rate}
    info = {"road": road.label, "speed": road.speed, "seed": seed, "realization": realization,
            "duration": (window.n - 1) * window.dt, "dt": window.dt, "design": design.to_dict(),
            "damper": damper.to_dict(), "f_max_N": f_max, "samples": window.n}
    return BoundResult(tuple(bounds), tuple(ladder), limits, info, histories)
