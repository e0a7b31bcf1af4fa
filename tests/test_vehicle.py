"""The CasADi model: structure of M, C, K, the paper's modal results (Tables 10-11), validation."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from numpy.testing import assert_allclose

from workbench import Design, DesignBounds, InputError, Vehicle, system_matrices
from workbench.modal import modal_analysis
from workbench.reproduce import align_mode_shapes
from workbench.vehicle import DESIGN_NAMES, PAPER_BOUNDS, VEHICLE_FIELDS, as_design_array
from workbench.settings import TimeFidelity


def hand_assembled(design: Design, v: Vehicle):
    """Independent assembly of M, C, K straight from Eqs. 10-15 (attachment vectors, docs/method.md), element by element."""
    k1, c1, k2, c2, k4, c4 = design.to_array()
    M = np.diag([v.seat_mass, v.body_mass, v.pitch_inertia, v.roll_inertia,
                 v.wheel_mass_front, v.wheel_mass_front, v.wheel_mass_rear, v.wheel_mass_rear])
    K = np.zeros((8, 8))
    C = np.zeros((8, 8))
    elements = [  # (dof, attachment on z2..z4, k, c)
        (0, (1, -v.l_s, -v.b_s), k1, c1),
        (4, (1, -v.l_f, v.b_r), k2, c2),
        (5, (1, -v.l_f, -v.b_l), k2, c2),
        (6, (1, v.l_r, -v.b_l), k4, c4),
        (7, (1, v.l_r, v.b_r), k4, c4),
    ]
    for dof, e, k, c in elements:
        d = np.zeros(8)
        d[dof] = 1.0
        d[1:4] -= e
        K += k * np.outer(d, d)
        C += c * np.outer(d, d)
    for dof in range(4, 8):
        K[dof, dof] += v.tyre_stiffness
        C[dof, dof] += v.tyre_damping
    return M, C, K


def test_matrices_equal_an_independent_assembly():
    design = Design(12000, 110, 9000, 3000, 20000, 1800)
    vehicle = Vehicle(b_r=0.45, l_s=0.35)
    s = system_matrices(design, vehicle)
    M, C, K = hand_assembled(design, vehicle)
    # Both are exact sums of the same products: agreement to rounding.
    assert_allclose(s.M[0], M, rtol=1e-14, atol=0)
    assert_allclose(s.C[0], C, rtol=1e-13, atol=1e-9)
    assert_allclose(s.K[0], K, rtol=1e-13, atol=1e-7)


def test_matrices_symmetric_and_definite():
    s = system_matrices(Design())
    for A in (s.M[0], s.C[0], s.K[0]):
        assert_allclose(A, A.T, rtol=0, atol=0)
    assert np.linalg.eigvalsh(s.M[0]).min() > 0
    assert np.linalg.eigvalsh(s.K[0]).min() > 0  # tyres ground every mode
    assert np.linalg.eigvalsh(s.C[0]).min() > 0


def test_static_loads_carry_the_sprung_weight():
    v = Vehicle()
    s = system_matrices(Design(), v)
    # Eqs. 30-33 distribute m2 g over the four wheels: the sum is exact.
    assert_allclose(s.static_load[0].sum(), v.body_mass * v.g, rtol=1e-14)
    # Moment balance about the CG, longitudinal and lateral.
    G = s.static_load[0]  # FR, FL, RL, RR
    assert_allclose((G[0] + G[1]) * v.l_f, (G[2] + G[3]) * v.l_r, rtol=1e-13)
    assert_allclose((G[0] + G[3]) * v.b_r, (G[1] + G[2]) * v.b_l, rtol=1e-13)


def test_rigid_body_heave_stretches_nothing():
    # Raising body, seat and wheels together by the same amount (z4 = z3 = 0) leaves every
    # suspension element unstretched: stroke rows and suspension forces vanish.
    s = system_matrices(Design())
    heave = np.array([1, 1, 0, 0, 1, 1, 1, 1.0])
    assert_allclose(s.stroke[0] @ heave, 0, atol=1e-15)
    assert_allclose(s.load_z[0] @ heave, 0, atol=1e-9)


def test_batch_equals_single_designs():
    x = np.array([[15000, 150, 15000, 2500, 17000, 2500], [8000, 200, 21000, 1300, 9000, 3600.0]])
    both = system_matrices(x)
    for i in range(2):
        one = system_matrices(x[i])
        for name in ("M", "C", "K", "B_disp", "B_vel", "stroke", "load_z", "load_v", "load_a", "static_load"):
            assert_allclose(getattr(both, name)[i], getattr(one, name)[0], rtol=0, atol=0)


def test_table_10_natural_frequencies(paper):
    f = modal_analysis().natural_frequencies
    # Table 10 prints four decimals; 1e-4 relative is the acceptance criterion and the print precision.
    assert_allclose(f, paper["table_10_natural_frequencies_hz"], rtol=1e-4)


def test_table_11_mode_shapes(paper):
    ref = np.array(paper["table_11_mode_shapes_columns"])
    shapes = align_mode_shapes(modal_analysis().mode_shapes, ref)
    # Table 11 prints four significant digits (entries down to 1e-6); 1e-4 absolute is the acceptance
    # criterion. Modes 5/6 and 7/8 are nearly degenerate pairs, the reason it is not tighter.
    assert_allclose(shapes, ref, atol=1e-4)


def test_modes_are_mass_normalised():
    m = modal_analysis()
    M = system_matrices(Design()).M[0]
    assert_allclose(m.mode_shapes @ M @ m.mode_shapes.T, np.eye(8), atol=1e-12)


def test_b_r_as_printed_does_not_reproduce_table_10(paper):
    # With Table 5's printed b_r = 0.25 m the modal results differ.
    f = modal_analysis(Design(), Vehicle(b_r=0.25)).natural_frequencies
    assert np.max(np.abs(f / paper["table_10_natural_frequencies_hz"] - 1)) > 1e-2


def test_reference_design_and_bounds(paper):
    dv = paper["design_variables"]
    assert list(DESIGN_NAMES) == dv["order"]
    assert_allclose(Design.reference().to_array(), dv["reference_x_R"], rtol=0)
    b = DesignBounds()
    assert_allclose(b.lower, dv["lower"], rtol=0)
    assert_allclose(b.upper, dv["upper"], rtol=0)
    assert b.contains(Design.reference())


def test_vehicle_defaults_match_table_5(paper):
    v, t = Vehicle(), paper["vehicle"]
    pairs = {"seat_mass": "m1_kg", "body_mass": "m2_kg", "pitch_inertia": "I_p_kgm2", "roll_inertia": "I_r_kgm2",
             "tyre_stiffness": "tyre_stiffness_N_per_m", "tyre_damping": "tyre_damping_Ns_per_m", "l_s": "l_s_m",
             "l_f": "l_f_m", "l_r": "l_r_m", "b_s": "b_s_m", "b_l": "b_l_m", "b_r": "b_r_m", "g": "g_m_per_s2"}
    for field, key in pairs.items():
        assert getattr(v, field) == t[key], field
    assert v.wheel_mass_front == t["wheel_mass_kg"]["FR"] == t["wheel_mass_kg"]["FL"]
    assert v.wheel_mass_rear == t["wheel_mass_kg"]["RL"] == t["wheel_mass_kg"]["RR"]


def test_out_of_bounds_design_is_flagged_not_refused():
    d = Design(k_seat=30000, c_rear=1000)
    assert d.out_of_bounds() == ("k_seat", "c_rear")
    with pytest.warns(UserWarning, match="k_seat, c_rear"):
        d.warn_if_out_of_bounds()
    assert modal_analysis(d).natural_frequencies.size == 8


bad_values = st.sampled_from([0.0, -1.0, -1e-300, math.nan, math.inf, -math.inf])


@settings(max_examples=140, deadline=None)
@given(which=st.sampled_from([(Design, "design", name) for name in DESIGN_NAMES]
                             + [(Vehicle, "vehicle", name) for name in VEHICLE_FIELDS]), value=bad_values)
def test_a_bad_design_or_vehicle_value_names_its_field(which, value):
    cls, prefix, field = which
    with pytest.raises(InputError) as err:
        cls(**{field: value})
    assert err.value.parameter == f"{prefix}.{field}" and isinstance(err.value, ValueError)
    if cls is Design:  # every design variable is a positive stiffness or damping
        assert "> 0" in str(err.value)


def test_bounds_validation():
    with pytest.raises(InputError, match="bounds.k_seat"):
        DesignBounds(lower=(22500, 75, 7500, 1250, 8500, 1250))
    with pytest.raises(InputError, match="bounds.lower"):
        DesignBounds(lower=(1, 2, 3))


def test_design_overrides_by_name():
    d = Design.from_mapping({"k_seat": 12000, "c_front": 3e3})
    assert d.k_seat == 12000 and d.c_front == 3000 and d.k_rear == 17000
    with pytest.raises(InputError, match="design variable"):
        Design.from_mapping({"k_sea": 1})


def test_raw_design_arrays_are_validated():
    with pytest.raises(InputError, match="design.c_front"):
        as_design_array([15000, 150, 15000, np.nan, 17000, 2500])
    with pytest.raises(InputError, match="shape"):
        as_design_array(np.ones((2, 5)))


def test_casadi_expressions_are_differentiable():
    import casadi as ca
    from workbench.model import symbolic_model
    m = symbolic_model()
    dK = ca.Function("dK", [m.x, m.p], [ca.jacobian(ca.vec(m.K), m.x)])
    J = np.asarray(dK(Design().to_array(), Vehicle().to_array()))
    # K is linear in the stiffnesses: ∂K/∂k_seat is d dᵀ of the seat element, exactly.
    d = np.zeros(8)
    d[0], d[1:4] = 1.0, -np.array([1, -0.3, -0.25])
    assert_allclose(J[:, 0].reshape(8, 8, order="F"), np.outer(d, d), atol=1e-15)


def test_defaults_are_the_papers_tables(paper):
    # Two encodings of Tables 5-6 and Eqs. 39-44: the code's defaults and the packaged copy of the
    # paper's figures (workbench/data/paper_reference.json, "source" names the paper). Exact.
    assert "Fossati" in paper["source"]
    t5, v = paper["vehicle"], Vehicle()
    assert (v.seat_mass, v.body_mass, v.pitch_inertia, v.roll_inertia) == (
        t5["m1_kg"], t5["m2_kg"], t5["I_p_kgm2"], t5["I_r_kgm2"])
    assert (v.wheel_mass_front, v.wheel_mass_rear) == (t5["wheel_mass_kg"]["FR"], t5["wheel_mass_kg"]["RL"])
    assert (v.tyre_stiffness, v.tyre_damping, v.g) == (
        t5["tyre_stiffness_N_per_m"], t5["tyre_damping_Ns_per_m"], t5["g_m_per_s2"])
    assert (v.l_s, v.l_f, v.l_r, v.b_s, v.b_l, v.b_r) == tuple(
        t5[k] for k in ("l_s_m", "l_f_m", "l_r_m", "b_s_m", "b_l_m", "b_r_m"))
    dv = paper["design_variables"]
    assert list(DESIGN_NAMES) == dv["order"]
    assert Design().to_array().tolist() == dv["reference_x_R"]
    assert list(PAPER_BOUNDS.lower) == dv["lower"] and list(PAPER_BOUNDS.upper) == dv["upper"]


def test_reproduction_flags_exactly_the_rows_outside_their_tolerance():
    # Against the paper's Tables 8-11: at the acceptance settings only the two aliased wheel-
    # acceleration variances and the absolute-convention F2 variance fall outside their sampling
    # tolerance, and they say why; F1 and the signed F2 do not reproduce (their note says so); every
    # other row is within its stated tolerance, the absolute-convention F2 mean within 3 %.
    from workbench.reproduce import reproduce
    rep = reproduce(fidelity=TimeFidelity(realizations=50, seed=1))
    outside = {r.quantity for r in rep.rows if r.within is False}
    assert outside == {"RMS zddot z5 var", "RMS zddot z8 var", "F2 (absolute |F_di/G_i|) var"}
    assert all("Nyquist" in r.note or "signed convention" in r.note for r in rep.rows if r.within is False)
    assert {r.quantity for r in rep.rows if r.within is None} == {"F1 mean", "F1 var", "F2 (signed, Eq. 25) mean"}
    absolute = next(r for r in rep.rows if r.quantity == "F2 (absolute |F_di/G_i|) mean")
    assert absolute.within and abs(absolute.relative_difference) < 0.03  # Table 9: 0.1811
    table = rep.to_markdown()
    assert table.count("✘ outside") == 3 and table.count("**does not reproduce**") == 3
