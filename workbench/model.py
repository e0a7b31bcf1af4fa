"""The CasADi symbolic model of the 8-DOF full car and its numeric matrices.

The model (Fossati et al. 2019, Eqs. 10-15; docs/method.md) is built **once** as CasADi expressions
of the design vector and the vehicle-parameter vector (:func:`symbolic_model`). Every numeric matrix
used anywhere in the workbench is obtained by evaluating these functions (:func:`system_matrices`),
so that the time-domain, frequency-domain and optimisation code cannot disagree about the model.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
import warnings
from dataclasses import dataclass, field
from typing import Sequence

import casadi as ca
import numpy as np

from workbench.errors import InputError, PlausibilityWarning
from workbench.statics import Statics, centre_of_gravity, payload_force, rest_notes, static_equilibrium
from workbench.vehicle import (
    CORNERS, DESIGN_NAMES, ELEMENT_DEFAULTS, ELEMENT_FIELDS, VEHICLE_FIELDS, Design, Vehicle, as_design_array,
)


# --------------------------------------------------------------------------------------------
# The CasADi symbolic model
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SymbolicModel:
    """The CasADi functions of the 8-DOF model; build it with :func:`symbolic_model`.

    Each function takes ``(x, p)``: the design vector (6, :data:`DESIGN_NAMES` order) and the
    vehicle vector (15, :data:`VEHICLE_FIELDS` order).

    Attributes
    ----------
    matrices : casadi.Function
        ``(x, p) -> (M, C, K, B_disp, B_vel)``: mass, damping and stiffness matrices (8×8) and
        the road-input matrices (8×4), so that ``P = B_disp r + B_vel ṙ`` (Eq. 14) for road
        displacements ``r`` (m) in the order FR, FL, RL, RR.
    outputs : casadi.Function
        ``(x, p) -> (stroke, load_z, load_v, load_a, static_load)``: ``stroke`` (4×8) maps z to
        the relative displacements f_d1..f_d4 (Eqs. 35-38, m); ``load_z``, ``load_v``, ``load_a``
        (4×8) map z, ż, z̈ to the dynamic wheel loads F_d1..F_d4 (Eqs. 26-29, N);
        ``static_load`` (4×1) the static wheel loads G_1..G_4 (Eqs. 30-33, N); ``factor_z``,
        ``factor_v``, ``factor_a`` (4×8) map z, ż, z̈ to the dynamic load factors F_di/G_i, and
        ``mean_factor_z``, ``mean_factor_v``, ``mean_factor_a`` (1×8) to their mean over the four
        wheels, the signal whose RMS is F2 (Eq. 25). The one definition of that mean.
    x, p : casadi.SX
        The symbols, for building further expressions (frequency response, NLPs).
    M, C, K, B_disp, B_vel, stroke, load_z, load_v, load_a, static_load, factor_*, mean_factor_* : casadi.SX
        The expressions themselves.
    """

    x: ca.SX
    p: ca.SX
    M: ca.SX
    C: ca.SX
    K: ca.SX
    B_disp: ca.SX
    B_vel: ca.SX
    stroke: ca.SX
    load_z: ca.SX
    load_v: ca.SX
    load_a: ca.SX
    static_load: ca.SX
    factor_z: ca.SX
    factor_v: ca.SX
    factor_a: ca.SX
    mean_factor_z: ca.SX
    mean_factor_v: ca.SX
    mean_factor_a: ca.SX
    matrices: ca.Function = field(repr=False)
    outputs: ca.Function = field(repr=False)


@functools.cache
def symbolic_model() -> SymbolicModel:
    """Build (once per process) the CasADi expressions of the 8-DOF model."""
    x = ca.SX.sym("x", 6)
    p = ca.SX.sym("p", len(VEHICLE_FIELDS))
    v = dict(zip(VEHICLE_FIELDS, ca.vertsplit(p)))
    k_seat, c_seat, k_front, c_front, k_rear, c_rear = ca.vertsplit(x)
    l_s, l_f, l_r, b_s, b_l, b_r = (v[n] for n in ("l_s", "l_f", "l_r", "b_s", "b_l", "b_r"))

    # Attachment vectors on (z2, z3, z4): a body point at x (rear +) and y (right +) moves by
    # z2 + x z3 + y z4 (Eqs. 35-38 fix the signs).
    seat_mount = (1, -l_s, -b_s)
    corner = {
        "FR": (1, -l_f, b_r),
        "FL": (1, -l_f, -b_l),
        "RL": (1, l_r, -b_l),
        "RR": (1, l_r, b_r),
    }
    wheel_dof = {"FR": 4, "FL": 5, "RL": 6, "RR": 7}
    spring = {"FR": (k_front, c_front), "FL": (k_front, c_front), "RL": (k_rear, c_rear), "RR": (k_rear, c_rear)}
    wheel_mass = {"FR": v["wheel_mass_front"], "FL": v["wheel_mass_front"],
                  "RL": v["wheel_mass_rear"], "RR": v["wheel_mass_rear"]}

    def relative(dof: int, attach: tuple) -> ca.SX:
        # d = u_dof - [0, e, 0 ...]: the element's elongation is d·z.
        d = ca.SX.zeros(8, 1)
        d[dof] = 1
        for j in range(3):
            d[1 + j] = d[1 + j] - attach[j]
        return d

    M = ca.diag(ca.vertcat(v["seat_mass"], v["body_mass"], v["pitch_inertia"], v["roll_inertia"],
                           wheel_mass["FR"], wheel_mass["FL"], wheel_mass["RL"], wheel_mass["RR"]))  # Eq. 11
    K = ca.SX.zeros(8, 8)
    C = ca.SX.zeros(8, 8)
    d_seat = relative(0, seat_mount)
    K += k_seat * (d_seat @ d_seat.T)
    C += c_seat * (d_seat @ d_seat.T)
    stroke_rows = []
    load_z_rows, load_v_rows, load_a_rows = [], [], []
    B_disp = ca.SX.zeros(8, 4)
    B_vel = ca.SX.zeros(8, 4)
    for j, name in enumerate(CORNERS):
        i = wheel_dof[name]
        d = relative(i, corner[name])
        k, c = spring[name]
        K += k * (d @ d.T)
        C += c * (d @ d.T)
        K[i, i] += v["tyre_stiffness"]
        C[i, i] += v["tyre_damping"]
        B_disp[i, j] = v["tyre_stiffness"]  # Eq. 14
        B_vel[i, j] = v["tyre_damping"]
        stroke_rows.append(-d.T)  # f_di = body corner − wheel (Eqs. 35-38)
        load_z_rows.append(k * d.T)  # Eqs. 26-29: F_di = c (ż_w − ż_corner) + k (z_w − z_corner) + m z̈_w
        load_v_rows.append(c * d.T)
        a = ca.SX.zeros(1, 8)
        a[i] = wheel_mass[name]
        load_a_rows.append(a)

    stroke = ca.vertcat(*stroke_rows)
    load_z = ca.vertcat(*load_z_rows)
    load_v = ca.vertcat(*load_v_rows)
    load_a = ca.vertcat(*load_a_rows)

    # Static wheel loads (Eqs. 30-33): wheel, seat and driver masses neglected.
    W = v["body_mass"] * v["g"]
    front, rear = l_r / (l_f + l_r), l_f / (l_f + l_r)
    right, left = b_l / (b_l + b_r), b_r / (b_l + b_r)
    static_load = ca.vertcat(W * front * right, W * front * left, W * rear * left, W * rear * right)
    # Dynamic load factors F_di / G_i, and their mean over the four wheels (the signal of F2, Eq. 25).
    inv_g = 1.0 / static_load
    factor = [load * ca.repmat(inv_g, 1, 8) for load in (load_z, load_v, load_a)]
    mean_factor = [ca.sum1(rows) / 4 for rows in factor]

    matrices = ca.Function("matrices", [x, p], [M, C, K, B_disp, B_vel],
                           ["x", "p"], ["M", "C", "K", "B_disp", "B_vel"])
    outputs = ca.Function("outputs", [x, p], [stroke, load_z, load_v, load_a, static_load, *factor, *mean_factor],
                          ["x", "p"], ["stroke", "load_z", "load_v", "load_a", "static_load", "factor_z", "factor_v",
                                       "factor_a", "mean_factor_z", "mean_factor_v", "mean_factor_a"])
    return SymbolicModel(x, p, M, C, K, B_disp, B_vel, stroke, load_z, load_v, load_a, static_load, *factor,
                         *mean_factor, matrices, outputs)


def check_linear(vehicle: "Vehicle", analysis: str) -> "Vehicle":
    """Refuse a nonlinear vehicle in an analysis that holds only for the linear car."""
    if not vehicle.is_linear:
        active = [n for n in ELEMENT_FIELDS if getattr(vehicle, n) != ELEMENT_DEFAULTS[n]]
        raise InputError("vehicle", ", ".join(f"{n}={getattr(vehicle, n)}" for n in active),
                         f"the linear car for {analysis} (a nonlinear vehicle runs in the time domain, "
                         "engine 'nonlinear')")
    return vehicle


@dataclass(frozen=True)
class SystemMatrices:
    """Numeric model matrices for a batch of designs, evaluated from :func:`symbolic_model`.

    Attributes
    ----------
    designs : ndarray, shape (n, 6)
    M, C, K : ndarray, shape (n, 8, 8), kg / N s/m / N/m (rotational rows in kg m², ...)
    B_disp, B_vel : ndarray, shape (n, 8, 4), N/m and N s/m
    stroke : ndarray, shape (n, 4, 8), maps z to relative displacements f_d (m)
    load_z, load_v, load_a : ndarray, shape (n, 4, 8), map z, ż, z̈ to dynamic wheel loads (N)
    static_load : ndarray, shape (n, 4), N
    factor_z, factor_v, factor_a : ndarray, shape (n, 4, 8), map z, ż, z̈ to F_di / G_i
    mean_factor_z, mean_factor_v, mean_factor_a : ndarray, shape (n, 1, 8), map z, ż, z̈ to the
        four-wheel mean load factor (the signal of F2)
    static_stroke : ndarray, shape (n, 4), m; the stroke of the laden rest position from the unladen
        one (0 without a payload): the DOFs z are measured from the laden rest position
    static_stop_force : ndarray, shape (n, 4), N; the stops' force at rest, in the element law's sign
        (0 unless a payload puts a corner on its stop)

    With a payload, ``static_load`` holds the laden static loads of :func:`laden_statics` and the
    load-factor rows divide by them.
    """

    designs: np.ndarray
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    B_disp: np.ndarray
    B_vel: np.ndarray
    stroke: np.ndarray
    load_z: np.ndarray
    load_v: np.ndarray
    load_a: np.ndarray
    static_load: np.ndarray
    factor_z: np.ndarray
    factor_v: np.ndarray
    factor_a: np.ndarray
    mean_factor_z: np.ndarray
    mean_factor_v: np.ndarray
    mean_factor_a: np.ndarray
    static_stroke: np.ndarray
    static_stop_force: np.ndarray

    @property
    def n_designs(self) -> int:
        return self.designs.shape[0]

    def __getitem__(self, index: "slice | np.ndarray") -> "SystemMatrices":
        """The matrices of a slice of the designs (views, no copies) or of an index array (copies)."""
        if not isinstance(index, (slice, np.ndarray)):
            raise TypeError("SystemMatrices takes a slice or an index array of designs")
        return SystemMatrices(*(getattr(self, f.name)[index] for f in dataclasses.fields(self)))


def corner_rates(designs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each corner's spring (N/m) and damping (N s/m) from design vectors (D, 6), shapes (D, 4): FR, FL
    share the front axle's, RL, RR the rear's."""
    x = np.asarray(designs, dtype=float)
    return (np.stack([x[:, 2], x[:, 2], x[:, 4], x[:, 4]], axis=1),
            np.stack([x[:, 3], x[:, 3], x[:, 5], x[:, 5]], axis=1))


def corner_elements(system: SystemMatrices, vehicle: "Vehicle") -> tuple[np.ndarray, ...]:
    """The model split at its corners: what the suspension elements and tyres leave, and theirs.

    Returns C₀, K₀ (D, 8, 8): the model without the four suspension elements and tyres (the seat
    element); the s_iᵀ s_i of each corner's stroke row (D, 4, 8, 8); and each corner's spring and
    damping k, c (D, 4) from the design (FR, FL front; RL, RR rear).
    """
    k, c = corner_rates(system.designs)
    outer = np.einsum("dij,dik->dijk", system.stroke, system.stroke)
    wheels = np.zeros((8, 8))
    wheels[np.arange(4, 8), np.arange(4, 8)] = 1.0
    C0 = system.C - np.einsum("di,dijk->djk", c, outer) - vehicle.tyre_damping * wheels
    K0 = system.K - np.einsum("di,dijk->djk", k, outer) - vehicle.tyre_stiffness * wheels
    return C0, K0, outer, k, c


@functools.lru_cache(maxsize=32)
def _mapped(name: str, n: int):
    """``symbolic_model().<name>`` mapped over n designs with dense outputs, and a CasADi
    FunctionBuffer over the map, which writes into numpy arrays directly: converting the outputs
    of a call (CasADi DMs) went through Python lists and took 6 times as long as the evaluation
    (20 designs: 0.86 ms against 0.14 ms). Building a map costs more than calling it, so it is
    kept; the lock serializes threads over the one buffer."""
    fun = getattr(symbolic_model(), name)
    inputs = [ca.MX.sym(fun.name_in(i), fun.sparsity_in(i)) for i in range(fun.n_in())]
    dense = ca.Function(name, inputs, [ca.densify(o) for o in fun.call(inputs)])
    buffer, trigger = dense.map(n).buffer()
    return fun, buffer, trigger, threading.Lock()


def _evaluate_mapped(name: str, designs: np.ndarray, vehicle: Vehicle) -> list[np.ndarray]:
    """The outputs of ``symbolic_model().<name>`` for each design, as arrays (n, rows, cols)."""
    n = designs.shape[0]
    fun, buffer, trigger, lock = _mapped(name, n)
    x = np.ascontiguousarray(designs, dtype=float)  # (n, 6) in C order is the map's (6, n) in CasADi's
    p = np.ascontiguousarray(np.broadcast_to(vehicle.to_array(), (n, len(VEHICLE_FIELDS))))
    result = [np.empty((n, fun.size2_out(i), fun.size1_out(i))) for i in range(fun.n_out())]  # column-major
    with lock:
        buffer.set_arg(0, memoryview(x))
        buffer.set_arg(1, memoryview(p))
        for i, out in enumerate(result):
            buffer.set_res(i, memoryview(out))
        trigger()
    return [out.transpose(0, 2, 1) for out in result]


def system_matrices(designs: Design | Sequence[Design] | np.ndarray,
                    vehicle: Vehicle | None = None, elements: np.ndarray | None = None) -> SystemMatrices:
    """Evaluate the symbolic model for one design or a batch.

    Parameters
    ----------
    designs : Design, sequence of Design, or array_like, shape (n, 6) or (6,)
        Design vectors in :data:`DESIGN_NAMES` order, SI units.
    vehicle : Vehicle, optional
        Fixed parameters; default :class:`Vehicle` (). With a payload, the model of the laden car
        about its laden rest position (:func:`laden_statics`).
    elements : ndarray, shape (n, ELEMENT_WIDTH), optional
        Per-design element parameters (:func:`vehicle_batch`), for the laden rest position on stops.
    """
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    M, C, K, Bd, Bv = _evaluate_mapped("matrices", x, vehicle)
    stroke, lz, lv, la, g, *factors = _evaluate_mapped("outputs", x, vehicle)
    check_dynamics(x, M, K)
    zero = np.zeros((x.shape[0], 4))
    if not vehicle.payload:
        return SystemMatrices(x, M, C, K, Bd, Bv, stroke, lz, lv, la, g[:, :, 0], *factors, zero, zero.copy())
    statics = _equilibrium(x, vehicle, K, stroke, elements)
    G = statics.corner_loads
    inv_g = (1.0 / G)[:, :, None]
    fz, fv, fa = lz * inv_g, lv * inv_g, la * inv_g
    return SystemMatrices(x, M, C, K, Bd, Bv, stroke, lz, lv, la, G, fz, fv, fa,
                          *(f.sum(axis=1, keepdims=True) / 4 for f in (fz, fv, fa)),  # the mean of Eq. 25
                          statics.static_stroke, statics.stop_force)


def _equilibrium(x: np.ndarray, vehicle: Vehicle, K: np.ndarray, stroke: np.ndarray,
                 elements: np.ndarray | None) -> Statics:
    """The laden rest position of designs x on ``vehicle`` (with a payload), from its matrices."""
    unladen = vehicle.unladen()
    G0 = _evaluate_mapped("outputs", x[:1], unladen)[4][0, :, 0]  # Eqs. 30-33 of the unladen car
    springs = corner_rates(x)[0]
    q = np.tile(vehicle.element_array(), (x.shape[0], 1)) if elements is None else elements
    try:
        return static_equilibrium(K, stroke, springs, G0, payload_force(vehicle.payload, vehicle.body_mass, vehicle.g),
                                  np.ascontiguousarray(q, dtype=float), mass=vehicle.laden_mass,
                                  cg=centre_of_gravity(vehicle.body_mass, vehicle.payload), corners=CORNERS)
    except InputError as exc:  # name the design that would lift a wheel
        if exc.parameter != "payload" or not hasattr(exc, "design_index"):
            raise
        design = ", ".join(f"{n}={v:g}" for n, v in zip(DESIGN_NAMES, x[exc.design_index]))
        masses = ", ".join(f"{p.mass:g} kg at ({p.x:g}, {p.y:g}) m" for p in vehicle.payload)
        raise InputError("payload", f"{masses}: {exc.value} of design {design}", exc.accepted) from None


def laden_statics(designs: Design | Sequence[Design] | np.ndarray, vehicle: Vehicle | None = None,
                  elements: np.ndarray | None = None) -> Statics:
    """The static equilibrium of designs on ``vehicle``: corner loads, deflections and stop preloads
    (:class:`workbench.statics.Statics`; the unladen car's loads are Eqs. 30-33 and its changes zero)."""
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    M, C, K, *_ = _evaluate_mapped("matrices", x, vehicle)
    stroke = _evaluate_mapped("outputs", x, vehicle)[0]
    check_dynamics(x, M, K)
    return _equilibrium(x, vehicle, K, stroke, elements)


def warn_implausible(designs: Design | Sequence[Design] | np.ndarray, vehicle: Vehicle | None = None,
                     labels: Sequence[str] | None = None, *, sag: bool = True) -> list[str]:
    """Warn (:class:`~workbench.errors.PlausibilityWarning`, one line each) where the vehicle leaves a passenger
    car's range (:meth:`Vehicle.plausibility`) or a design rests on a stop or sags implausibly at rest
    (:func:`workbench.statics.rest_notes`; ``sag=False``: the stops only); return the lines."""
    vehicle = vehicle or Vehicle()
    x = as_design_array(designs)
    labels = list(labels) if labels is not None else (["the design"] if len(x) == 1 else
                                                      [f"design {i + 1}" for i in range(len(x))])
    notes = vehicle.plausibility() + rest_notes(laden_statics(x, vehicle), labels, CORNERS, sag=sag)
    for note in notes:
        warnings.warn(note, PlausibilityWarning, stacklevel=2)
    return notes


#: Natural frequencies outside this band (Hz) mean a vanishing or absurd mass or spring: refused.
VALID_FREQUENCY_BAND = (1e-3, 1e4)


class NearSingularError(InputError):
    """A design or vehicle whose dynamics are numerically degenerate (refused, with the reason)."""


def _undamped_modes(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ω² (NaN where K is not finite) and the natural frequencies (Hz) of each design, shape (n, 8)."""
    with np.errstate(all="ignore"):
        d = 1.0 / np.sqrt(np.einsum("nii->ni", M))  # M is diagonal: M^-1/2 K M^-1/2 has the same modes
        A = K * d[:, :, None] * d[:, None, :]
        finite = np.all(np.isfinite(A), axis=(1, 2))  # a huge parameter can overflow K to inf
        omega2 = np.full(K.shape[:2], np.nan)
        if finite.any():
            omega2[finite] = np.linalg.eigvalsh(A[finite])
        return omega2, np.sqrt(np.abs(omega2)) / (2 * np.pi)


def highest_natural_frequency(system: SystemMatrices) -> float:
    """The highest undamped natural frequency over a batch, Hz (the wheel hop on the paper's car)."""
    return float(np.nanmax(_undamped_modes(system.M, system.K)[1]))


def check_dynamics(designs: np.ndarray, M: np.ndarray, K: np.ndarray) -> None:
    """Refuse near-singular dynamics: every natural frequency must lie in :data:`VALID_FREQUENCY_BAND`.

    A mass or spring that is positive but vanishing (or enormous) passes field validation yet
    makes K or M nearly singular: its mode goes to 0 or to infinity, and time integration or the
    periodic steady state would return numbers without meaning.
    """
    omega2, f = _undamped_modes(M, K)
    lo, hi = VALID_FREQUENCY_BAND
    bad = ~np.all(np.isfinite(f) & (omega2 > 0) & (f >= lo) & (f <= hi), axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        fi = f[i][np.isfinite(f[i])]
        found = f"natural frequencies {fi.min():.3g} to {fi.max():.3g} Hz" if fi.size else "non-finite matrices"
        raise NearSingularError(
            "model dynamics", f"{found} for design {dict(zip(DESIGN_NAMES, designs[i].tolist()))}",
            f"every natural frequency in [{lo:g}, {hi:g}] Hz (a vanishing or absurd mass or spring of the "
            "design or the vehicle)")
