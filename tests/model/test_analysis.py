"""The paper's analysis (Proposition 1, Theorem 1) as computed by omnimav_fmu.analysis, and
``omnimav analyze``."""
from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from harness.commands.cli import main as cli_main
from omnimav_fmu import Vehicle, VehicleParams
from omnimav_fmu import analysis as an
from omnimav_fmu.extension import hover_compensator_state, output_derivatives

ANGLES_DEG = np.arange(-170.0, 171.0, 10.0)
REGULAR_DEG = ANGLES_DEG[np.abs(np.abs(ANGLES_DEG) - 90.0) > 1e-9]


@pytest.fixture(scope="module")
def type1() -> Vehicle:
    return Vehicle(VehicleParams(vehicle_type=1, n_links=3))


@pytest.fixture(scope="module")
def opt2() -> Vehicle:
    return Vehicle(VehicleParams())


@pytest.fixture(scope="module", params=[2, 1], ids=["opt2", "opt1"])
def type2(request) -> Vehicle:
    return Vehicle(VehicleParams(option=request.param))


def equilibrium_state(vehicle: Vehicle, phi_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q, qd, u = vehicle.equilibrium(0.3, -0.4, math.radians(phi_deg))
    return q, np.concatenate((q, qd)), u


def random_type2_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """x, z away from the singular set (|cos theta_1| > 0.2, u_Ns > 5)."""
    while True:
        q = np.concatenate((rng.uniform(-3, 3, 2), rng.uniform(-math.pi, math.pi, 3)))
        if abs(math.cos(q[3])) > 0.2:
            break
    x = np.concatenate((q, rng.normal(0.0, 1.0, 5)))
    z = np.array([rng.uniform(5, 60), rng.uniform(5, 60), rng.normal(), rng.normal()])
    return x, z


def central_difference(f, x: np.ndarray, h: float) -> np.ndarray:
    return np.column_stack([(np.asarray(f(x + h * e)) - np.asarray(f(x - h * e))) / (2 * h) for e in np.eye(len(x))])


# ------------------------------------------------------------------ helpers
def test_numerical_rank_ignores_units_but_not_round_off():
    assert an.numerical_rank(np.array([[1e-3, 0.0], [0.0, 1e3]])) == 2
    assert an.numerical_rank(np.array([[1.0, 1e-17], [0.0, -2e-17]])) == 1
    assert an.numerical_rank(np.array([[1.0, 2.0], [2.0, 4.0 + 1e-14]])) == 1
    assert an.numerical_rank(np.zeros((3, 2))) == 0


# ------------------------------------------------------------------ wrench
def test_wrench_jacobians_match_finite_differences(type1, type2):
    rng = np.random.default_rng(11)
    for vehicle in (type1, type2):
        q = rng.uniform(-math.pi, math.pi, vehicle.n_q)
        u = rng.uniform(5, 40, vehicle.n_u)
        np.testing.assert_allclose(an.wrench_input_jacobian(vehicle, q),
                                   central_difference(lambda v: an.wrench(vehicle, q, v), u, 1e-3), atol=1e-10)
        np.testing.assert_allclose(an.wrench_state_jacobian(vehicle, q, u),
                                   central_difference(lambda s: an.wrench(vehicle, s, u), q, 1e-6), atol=1e-7)


def test_wrench_has_no_friction():
    vehicle = Vehicle(VehicleParams(vehicle_type=1, n_links=3))
    q, u = np.array([0.0, 0.0, 0.4, 0.1, -0.2, 0.3]), np.array([10.0, 20.0, 30.0])
    Q = vehicle.generalized_force(q, np.full(6, 2.0), u)
    np.testing.assert_array_equal(an.wrench(vehicle, q, u), Q[:3])


def test_type1_wrench_rank_two_at_every_equilibrium(type1):
    for phi in ANGLES_DEG:
        q, _, _ = equilibrium_state(type1, phi)
        J = an.wrench_input_jacobian(type1, q)
        assert an.wrench_rank(type1, q) == 2, phi
        assert np.abs(J[0]).max() < 1e-12  # no lateral force at equilibrium
    q[3:] += (0.1, -0.05, 0.2)
    assert an.wrench_rank(type1, q) == 3


# ------------------------------------------------------------------ full allocation matrix
def test_full_allocation_rank_three_except_at_ninety_degrees(type2):
    dets = {}
    for phi in ANGLES_DEG:
        q, _, u = equilibrium_state(type2, phi)
        F = an.full_allocation_matrix(type2, q, u)
        assert F.shape == (3, 3)
        dets[phi] = an.allocation_determinant(type2, q, u)
        assert an.numerical_rank(F) == (2 if abs(abs(phi) - 90) < 1e-9 else 3), phi
    scale = max(abs(d) for d in dets.values())
    assert abs(dets[90.0]) < 1e-12 * scale and abs(dets[-90.0]) < 1e-12 * scale


def test_allocation_determinant_proportional_to_cos_theta1_u_ns(type2):
    """det F_a / (cos(theta_1) u_Ns) has one sign and no zero, at equilibria and random states;
    for option 2 it is one constant."""
    rng = np.random.default_rng(12)
    ratios = []
    for phi in REGULAR_DEG:
        q, _, u = equilibrium_state(type2, phi)
        ratios.append(an.allocation_determinant(type2, q, u) / (math.cos(q[3]) * u[1]))
    for _ in range(30):
        x, z = random_type2_state(rng)
        u = np.array([z[0], z[1], rng.normal()])
        ratios.append(an.allocation_determinant(type2, x[:5], u) / (math.cos(x[3]) * u[1]))
    ratios = np.array(ratios)
    assert np.all(ratios > 0) or np.all(ratios < 0)
    assert np.abs(ratios).min() > 1e-3 * np.abs(ratios).max()
    if type2.config.option == 2:
        np.testing.assert_allclose(ratios, ratios[0], rtol=1e-9)


def test_allocation_vanishes_with_u_ns(opt2):
    q, _, u = equilibrium_state(opt2, 30.0)
    u[1] = 0.0
    assert abs(an.allocation_determinant(opt2, q, u)) < 1e-12
    assert an.numerical_rank(an.full_allocation_matrix(opt2, q, u)) == 2


def test_full_allocation_is_the_input_coefficient_of_the_wrench_second_derivative(type2):
    """W'' along the motion (Taylor polynomial of q from the exact jets, thrust ramps) differs by
    F_a e_j when input j of w = (u_1'', u_Ns'', u_Nd | tau_a) changes by one."""
    rng = np.random.default_rng(13)
    x, z = random_type2_state(rng)
    q, qd = x[:5], x[5:]
    h = 1e-4

    def wrench_second_derivative(w: np.ndarray) -> np.ndarray:
        u, ud, udd = np.array([z[0], z[1], w[2]]), np.array([z[2], z[3], 0.0]), np.array([w[0], w[1], 0.0])
        qdd, qddd, qdddd = type2.derivative_jets(q, qd, u, ud, udd)
        samples = []
        for t in (-h, 0.0, h):
            q_t = q + qd * t + qdd * t ** 2 / 2 + qddd * t ** 3 / 6 + qdddd * t ** 4 / 24
            samples.append(an.wrench(type2, q_t, u + ud * t + udd * t ** 2 / 2))
        return (samples[0] - 2 * samples[1] + samples[2]) / h ** 2

    base = wrench_second_derivative(np.zeros(3))
    F_fd = np.column_stack([wrench_second_derivative(e) - base for e in np.eye(3)])
    F = an.full_allocation_matrix(type2, q, np.array([z[0], z[1], 0.0]))
    np.testing.assert_allclose(F, F_fd, atol=1e-5 * np.abs(F).max())


# ------------------------------------------------------------------ omnidirectionality
def test_classification(type1, type2):
    grid = an.orientation_grid()
    hover1, hover2 = an.hover_orientations(type1, grid), an.hover_orientations(type2, grid)
    assert hover1.all() and hover2.all()
    for phi in ANGLES_DEG:
        q, _, u = equilibrium_state(type1, phi)
        assert an.omnidirectionality(type1, q, u, hover1).classification == an.NOT
        q, _, u = equilibrium_state(type2, phi)
        expected = an.NOT if abs(abs(phi) - 90) < 1e-9 else an.FULLY
        assert an.omnidirectionality(type2, q, u, hover2).classification == expected, phi


def test_condition_two_can_fail():
    """One passive link hovers only where its thrust has no moment (phi = +-90 deg); a thrust
    bound below the weight share forbids hovering anywhere."""
    grid = an.orientation_grid()
    single = Vehicle(VehicleParams(vehicle_type=1, n_links=1))
    hover = an.hover_orientations(single, grid)
    np.testing.assert_allclose(np.sort(np.rad2deg(grid[hover])), [-90.0, 90.0])
    vehicle = Vehicle(VehicleParams())
    weight = vehicle.params.m_tot * vehicle.params.g
    assert not an.hover_orientations(vehicle, grid[::8], max_thrust=0.49 * weight).any()
    assert an.hover_orientations(vehicle, grid[::8], max_thrust=0.51 * weight).all()
    assert an.classify(3, hover) == an.PARTIALLY
    assert an.classify(3, np.zeros(4, bool)) == an.NOT
    assert an.classify(2, np.ones(4, bool)) == an.NOT
    assert an.classify(3, np.ones(4, bool)) == an.FULLY


# ------------------------------------------------------------------ decoupling and relative degree
def test_type1_plant_decoupling_rank_two_at_equilibria_and_varies_nearby(type1):
    for phi in ANGLES_DEG:
        _, x, _ = equilibrium_state(type1, phi)
        D = an.plant_decoupling_matrix(type1, x)
        np.testing.assert_allclose(D, an.paper_plant_decoupling_matrix(type1, x[:6]), atol=1e-14)
        assert an.numerical_rank(D) == 2
        assert not an.plant_relative_degree(type1, x).vector
        assert an.numerical_rank(an.plant_decoupling_matrix(type1, an.nearby_state(type1, math.radians(phi)))) == 3


def test_type2_plant_decoupling(type2):
    """Rank 2 at every equilibrium with phi_d != +-90 deg, so no vector relative degree. Option 2:
    the u_Nd column is zero and equals the paper's (M^-1 J_Q)'. Option 1: the servo's reaction
    gives a tau_a column proportional to I_p."""
    for phi in REGULAR_DEG:
        _, x, _ = equilibrium_state(type2, phi)
        D = an.plant_decoupling_matrix(type2, x)
        assert an.numerical_rank(D) == 2, phi
        assert not an.plant_relative_degree(type2, x).vector
    if type2.config.option == 2:
        np.testing.assert_allclose(D, an.paper_plant_decoupling_matrix(type2, x[:5]), atol=1e-14)
        assert np.abs(D[:, 2]).max() < 1e-12
        for phi in (-90.0, 90.0):  # both thrust lines through the body's CoM
            assert an.numerical_rank(an.plant_decoupling_matrix(type2, equilibrium_state(type2, phi)[1])) == 1
        assert an.numerical_rank(an.plant_decoupling_matrix(type2, an.nearby_state(type2, 0.5))) == 2
    else:
        assert an.numerical_rank(an.plant_decoupling_matrix(type2, an.nearby_state(type2, 0.5))) == 3
        lighter = Vehicle(type2.params.with_values(I_p=type2.params.I_p / 10))
        column = an.plant_decoupling_matrix(type2, x)[:, 2]
        light_column = an.plant_decoupling_matrix(lighter, x)[:, 2]
        assert np.abs(column).max() > 1e-6
        np.testing.assert_allclose(light_column, column / 10, rtol=1e-2)


def test_extended_system_relative_degree_444_internal_dimension_two(opt2):
    z = hover_compensator_state(opt2)
    for phi in ANGLES_DEG:
        _, x, _ = equilibrium_state(opt2, phi)
        rd = an.extended_relative_degree(opt2, x, z)
        assert rd.degrees == (4, 4, 4)
        if abs(abs(phi) - 90) < 1e-9:
            assert an.numerical_rank(an.extended_decoupling_matrix(opt2, x, z)) == 2
            assert not rd.vector
        else:
            assert an.numerical_rank(an.extended_decoupling_matrix(opt2, x, z)) == 3
            assert rd.vector and rd.internal_dimension == 2
    rng = np.random.default_rng(14)
    for _ in range(10):
        x, z = random_type2_state(rng)
        rd = an.extended_relative_degree(opt2, x, z)
        assert rd.vector and rd.degrees == (4, 4, 4) and rd.internal_dimension == 2


def test_extended_determinant_has_the_papers_form(opt2):
    """det D = c u_Ns cos(theta_1) / (l_1 + l_2 cos^2(theta_1)), the form the paper gives for det F_a:
    (u_Ns cos(theta_1) / det D) is affine in cos^2(theta_1)."""
    rng = np.random.default_rng(15)
    c2, inverse = [], []
    for _ in range(20):
        x, z = random_type2_state(rng)
        c2.append(math.cos(x[3]) ** 2)
        inverse.append(math.cos(x[3]) * z[1] / np.linalg.det(an.extended_decoupling_matrix(opt2, x, z)))
    fit = np.polyfit(c2, inverse, 1, full=True)
    slope, intercept = fit[0]
    assert abs(slope) > 1e-3 * abs(intercept)
    np.testing.assert_allclose(np.polyval(fit[0], c2), inverse, rtol=1e-9)


def test_option1_extension_has_no_vector_relative_degree():
    """With the servo, y'' depends on tau_a (link N's inertia reaction): relative degrees (2, 4, 2)."""
    vehicle = Vehicle(VehicleParams(option=1))
    _, x, _ = equilibrium_state(vehicle, 30.0)
    rd = an.extended_relative_degree(vehicle, x, hover_compensator_state(vehicle))
    assert rd.degrees == (2, 4, 2) and not rd.vector


def test_option1_relative_degrees_and_the_negligible_link_n_assumption():
    """(3, 4, 2) at phi_d = 0 (the reaction reaches x'' only off the vertical), (2, 4, 2) at other
    equilibria; with link N's inertia negligible (the paper's option-1 assumption) the reaction
    vanishes with it and the extension has the vector relative degree (4, 4, 4)."""
    found = an.servo_relative_degrees(VehicleParams(option=1), (0.0, 30.0, -60.0))
    assert found.actual == {0.0: (3, 4, 2), 30.0: (2, 4, 2), -60.0: (2, 4, 2)}
    assert set(found.negligible.values()) == {(4, 4, 4)}
    smaller = an.servo_relative_degrees(VehicleParams(option=1, I_p=1.86e-4), (30.0,))
    assert smaller.reaction[30.0] < 0.2 * found.reaction[30.0]  # the reaction scales with I_p
    with pytest.raises(ValueError, match="needs Type 2, N = 2, option 1"):
        an.servo_relative_degrees(VehicleParams(), (0.0,))


# ------------------------------------------------------------------ zero dynamics
def test_zero_dynamics_point_is_on_the_manifold(opt2):
    pose = (1.0, 2.0, math.radians(40.0))
    for eta in ((-0.7, 0.0), (0.2, 1.5), (-1.2, -2.0)):
        point = an.zero_dynamics_point(opt2, eta, pose)
        np.testing.assert_allclose(point.x[:3], pose)
        derivatives = output_derivatives(opt2, point.x, point.z, point.w)
        assert np.abs(derivatives).max() < 1e-8
        assert point.z[1] > 0.0


def test_zero_dynamics_is_a_damped_pendulum_about_the_fixed_joint(opt2):
    """With the body at rest link 1 swings about a fixed joint; its thrust passes through the
    joint: theta_1'' = -(m_p g c sin(phi_d + theta_1) + b_f theta_1') / (I_p + m_p c^2)."""
    p = opt2.params
    rng = np.random.default_rng(16)
    for _ in range(10):
        pose = (rng.normal(), rng.normal(), rng.uniform(-1.4, 1.4))
        eta = (rng.uniform(-1.2, 1.2) - pose[2], rng.normal(0.0, 2.0))
        expected = -(p.m_p * p.g * p.c * math.sin(pose[2] + eta[0]) + p.b_f * eta[1]) / (p.I_p + p.m_p * p.c ** 2)
        np.testing.assert_allclose(an.zero_dynamics_field(opt2, eta, pose), [eta[1], expected], rtol=1e-9, atol=1e-9)


def test_zero_dynamics_stable_at_desired_equilibrium_with_friction_only(opt2):
    for phi_deg in (0.0, 60.0, -45.0):
        pose = (0.0, 0.0, math.radians(phi_deg))
        np.testing.assert_allclose(an.zero_dynamics_field(opt2, (-pose[2], 0.0), pose), 0.0, atol=1e-9)
        assert np.linalg.eigvals(an.zero_dynamics_jacobian(opt2, pose)).real.max() < -0.5
    frictionless = Vehicle(opt2.params.with_values(b_f=0.0))
    eig = np.linalg.eigvals(an.zero_dynamics_jacobian(frictionless, (0.0, 0.0, 0.3)))
    assert np.abs(eig.real).max() < 1e-6 and np.abs(eig.imag).min() > 1.0


def test_zero_dynamics_refuses_singular_and_unsupported():
    vehicle = Vehicle(VehicleParams())
    with pytest.raises(ValueError, match="cos"):
        an.zero_dynamics_point(vehicle, (math.pi / 2, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="option 1"):
        an.zero_dynamics_field(Vehicle(VehicleParams(option=1)), (0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="N = 2"):
        an.zero_dynamics_field(Vehicle(VehicleParams(vehicle_type=1, n_links=3)), (0.0, 0.0), (0.0, 0.0, 0.0))


# ------------------------------------------------------------------ omnimav analyze
def test_omnimav_analyze_prints_and_writes_the_table(tmp_path, capsys):
    path = tmp_path / "analysis.csv"
    assert cli_main(["analyze", "--csv", str(path)]) == 0
    out = capsys.readouterr().out
    assert "rank dW/du" in out and "det F_a" in out
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 3 * len(ANGLES_DEG)
    by_vehicle: dict[str, list[dict]] = {}
    for r in rows:
        by_vehicle.setdefault(r["vehicle"], []).append(r)
    t1, o2, o1 = by_vehicle["Type 1 N=3"], by_vehicle["Type 2 N=2 opt 2"], by_vehicle["Type 2 N=2 opt 1"]
    assert {r["rank dW/du"] for r in t1} == {"2"} and {r["class"] for r in t1} == {"not"}
    assert {r["D"] for r in t1} == {"2"} and {r["D near"] for r in t1} == {"3"}
    singular = {r["phi_d [deg]"] for r in o2 if r["class"] == "not"}
    assert singular == {"-90", "90"}
    regular = [r for r in o2 if r["phi_d [deg]"] not in singular]
    assert {(r["D ext"], r["r ext"], r["vector"], r["internal"]) for r in regular} == {("3", "(4,4,4)", "yes", "2")}
    assert {r["vector"] for r in o1} == {"no"}
