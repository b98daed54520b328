"""The model core: mass matrix, energy, Jacobians, jets, equilibria, the paper's N = 2 expressions,
symbolic vs generated code, and parameter validation."""
from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from omnimav_fmu import ModelConfig, Vehicle, VehicleParams
from omnimav_fmu.kernels.derivation import derive

CONFIGS = {
    "type2_n2_opt2": VehicleParams(),
    "type2_n2_opt1": VehicleParams(option=1),
    "type1_n3": VehicleParams(vehicle_type=1, n_links=3),
    "type1_n1": VehicleParams(vehicle_type=1, n_links=1),
    "type2_n3_opt2": VehicleParams(n_links=3),
}
MAIN = ("type2_n2_opt2", "type2_n2_opt1", "type1_n3")
EQUILIBRIUM_ANGLES = np.deg2rad(np.arange(-170.0, 171.0, 10.0))


@pytest.fixture(scope="module", params=list(CONFIGS))
def any_vehicle(request) -> Vehicle:
    return Vehicle(CONFIGS[request.param])


@pytest.fixture(scope="module", params=MAIN)
def main_vehicle(request) -> Vehicle:
    return Vehicle(CONFIGS[request.param])


def random_state(vehicle: Vehicle, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, q', u with angles anywhere, moderate rates and positive thrusts."""
    n, m = vehicle.n_q, vehicle.n_u
    q = np.concatenate((rng.uniform(-5, 5, 2), rng.uniform(-math.pi, math.pi, n - 2)))
    qd = rng.normal(0.0, 1.0, n)
    u = rng.uniform(5.0, 40.0, m)
    if vehicle.config.vehicle_type == 2:
        u[-1] = rng.normal(0.0, 3.0)
    return q, qd, u


# ------------------------------------------------------------------ mass matrix and energy
def test_mass_matrix_symmetric_positive_definite(any_vehicle):
    rng = np.random.default_rng(1)
    for _ in range(50):
        q, qd, _ = random_state(any_vehicle, rng)
        M = any_vehicle.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 1e-4
        T, _ = any_vehicle.energy(q, qd)
        assert T == pytest.approx(0.5 * qd @ M @ qd, rel=1e-12)


@pytest.mark.parametrize("name", ["type2_n2_opt2", "type1_n3"])
def test_energy_conserved_without_thrust_and_friction(name):
    """u = 0, b_f = 0: T + U is constant; drift relative to the kinetic energy exchanged."""
    vehicle = Vehicle(CONFIGS[name].with_values(b_f=0.0))
    rng = np.random.default_rng(2)
    q0, qd0, _ = random_state(vehicle, rng)
    zero = np.zeros(vehicle.n_u)
    sol = solve_ivp(lambda t, x: vehicle.state_derivative(x, zero), (0.0, 10.0), np.concatenate((q0, qd0)),
                    method="DOP853", rtol=1e-12, atol=1e-12, dense_output=False, t_eval=np.linspace(0, 10, 201))
    assert sol.success
    n = vehicle.n_q
    T, U = np.array([vehicle.energy(x[:n], x[n:]) for x in sol.y.T]).T
    E = T + U
    drift = np.abs(E - E[0]).max() / T.max()
    assert T.max() > 1e3  # ten seconds of free fall: the energy exchanged is large
    assert drift < 1e-8, drift


def test_friction_dissipates():
    """The same test fails with friction: the energy check can tell."""
    vehicle = Vehicle(CONFIGS["type1_n3"])
    q0, qd0, _ = random_state(vehicle, np.random.default_rng(2))
    zero = np.zeros(vehicle.n_u)
    sol = solve_ivp(lambda t, x: vehicle.state_derivative(x, zero), (0.0, 2.0), np.concatenate((q0, qd0)),
                    method="DOP853", rtol=1e-10, atol=1e-10)
    n = vehicle.n_q
    E0, E1 = (sum(vehicle.energy(x[:n], x[n:])) for x in (sol.y[:, 0], sol.y[:, -1]))
    assert E1 < E0 - 1e-3


# ------------------------------------------------------------------ Jacobians vs finite differences
def central_difference(f, x: np.ndarray, h: float) -> np.ndarray:
    columns = []
    for e in np.eye(len(x)):
        columns.append((np.asarray(f(x + h * e)) - np.asarray(f(x - h * e))) / (2 * h))
    return np.column_stack(columns)


def test_state_jacobian_matches_finite_differences(any_vehicle):
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd, u = random_state(any_vehicle, rng)
        x = np.concatenate((q, qd))
        A, B = any_vehicle.state_jacobian(x, u)
        A_fd = central_difference(lambda s: any_vehicle.state_derivative(s, u), x, 1e-6)
        B_fd = central_difference(lambda v: any_vehicle.state_derivative(x, v), u, 1e-4)
        np.testing.assert_allclose(A, A_fd, atol=1e-6 * max(1.0, np.abs(A).max()))
        np.testing.assert_allclose(B, B_fd, atol=1e-8 * max(1.0, np.abs(B).max()))


def test_input_jacobian_matches_finite_differences(any_vehicle):
    rng = np.random.default_rng(4)
    q, qd, u = random_state(any_vehicle, rng)
    J_fd = central_difference(lambda v: any_vehicle.generalized_force(q, qd, v), u, 1e-3)
    np.testing.assert_allclose(any_vehicle.input_jacobian(q), J_fd, atol=1e-10)


def five_point(values: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives at the centre of samples at -2h, -h, 0, h, 2h (error O(h^4))."""
    m2, m1, c, p1, p2 = values
    first = (m2 - 8 * m1 + 8 * p1 - p2) / (12 * h)
    second = (-m2 + 16 * m1 - 30 * c + 16 * p1 - p2) / (12 * h * h)
    return first, second


def test_derivative_jets_match_finite_differences_along_trajectory(main_vehicle):
    """q''' and q'''' from the jets equal differences of q''(t) along an integrated motion."""
    vehicle = main_vehicle
    rng = np.random.default_rng(5)
    q, qd, u = random_state(vehicle, rng)
    ud, udd = rng.normal(0.0, 2.0, vehicle.n_u), rng.normal(0.0, 2.0, vehicle.n_u)
    u_of = lambda t: u + ud * t + 0.5 * udd * t * t  # noqa: E731
    n, h = vehicle.n_q, 1e-3
    x0 = np.concatenate((q, qd))
    rhs = lambda t, x: vehicle.state_derivative(x, u_of(t))  # noqa: E731
    times = np.array([-2, -1, 0, 1, 2]) * h
    states = {0.0: x0}
    for span in ((0.0, -2 * h), (0.0, 2 * h)):
        sol = solve_ivp(rhs, span, x0, method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
        for t in times:
            if (t - span[0]) * (t - span[1]) <= 0 and t != 0.0:
                states[t] = sol.sol(t)
    qdd_samples = np.array([vehicle.accelerations(states[t][:n], states[t][n:], u_of(t)) for t in times])
    qddd_fd, qdddd_fd = five_point(qdd_samples, h)
    qdd, qddd, qdddd = vehicle.derivative_jets(q, qd, u, ud, udd)
    np.testing.assert_allclose(qdd, qdd_samples[2], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(qddd, qddd_fd, atol=1e-4 * max(1.0, np.abs(qddd).max()))
    np.testing.assert_allclose(qdddd, qdddd_fd, atol=1e-4 * max(1.0, np.abs(qdddd).max()))


def test_compiled_and_python_paths_agree(any_vehicle):
    """Accelerations and jets of the compiled backend equal the pure-Python reference
    (states where the LU solve pivots included)."""
    if any_vehicle.compiled is None:
        pytest.skip("no compiled backend here (no C compiler, or OMNIMAV_BACKEND=python)")
    rng = np.random.default_rng(8)
    for _ in range(100):
        q, qd, u = random_state(any_vehicle, rng)
        ud, udd = rng.normal(0.0, 2.0, any_vehicle.n_u), rng.normal(0.0, 2.0, any_vehicle.n_u)
        reference = any_vehicle.python_accelerations(q, qd, u, (0.1, -0.2, 0.3))
        np.testing.assert_allclose(any_vehicle.accelerations(q, qd, u, (0.1, -0.2, 0.3)), reference,
                                   atol=1e-12 * np.abs(reference).max())
        for fast, slow in zip(any_vehicle.derivative_jets(q, qd, u, ud, udd),
                              any_vehicle.python_derivative_jets(q, qd, u, ud, udd)):
            np.testing.assert_allclose(fast, slow, atol=1e-11 * np.abs(slow).max())



def test_compiled_and_python_rk4_agree(any_vehicle):
    """One communication step of the plant (several RK4 sub-steps, disturbance included): the C
    advance (what the FMUs and loops run) equals integrate.python_advance (the fallback's RK4,
    here on the same compiled q'': the two agree to the last bits, 0 measured; one sub-step more
    or less would differ by ~1e-13)."""
    from omnimav_fmu.integrate import advance, python_advance, substeps

    if any_vehicle.compiled is None:
        pytest.skip("no compiled backend here (no C compiler, or OMNIMAV_BACKEND=python)")
    rng = np.random.default_rng(9)
    for h, max_step in ((1e-3, 1e-3), (0.01, 1e-3), (0.013, 4e-3)):
        q, qd, u = random_state(any_vehicle, rng)
        x, d = np.concatenate((q, qd)), rng.normal(0.0, 0.5, 3)
        slow = python_advance(any_vehicle, x, u, d, h, substeps(h, max_step))
        np.testing.assert_allclose(advance(any_vehicle, x, u, d, h, max_step), slow, rtol=0,
                                   atol=1e-15 * np.abs(slow).max())
        assert not np.allclose(slow, x)  # the step moved the state

# ------------------------------------------------------------------ equilibria
@pytest.mark.parametrize("name", ["type2_n2_opt2", "type2_n2_opt1", "type1_n3", "type2_n3_opt2"])
def test_equilibrium_residual(name):
    """Every propeller vertical with hover thrusts is at rest at every orientation.

    (Type 1 with N = 1 has no equilibrium away from phi = +-90 deg: its one thrust has a moment.)
    """
    vehicle = Vehicle(CONFIGS[name])
    for phi in EQUILIBRIUM_ANGLES:
        q, qd, u = vehicle.equilibrium(1.5, -2.0, phi)
        assert np.allclose(q[3:] + phi, 0.0)
        residual = vehicle.state_derivative(np.concatenate((q, qd)), u)
        assert np.abs(residual).max() < 1e-12, (np.rad2deg(phi), residual)


def test_equilibrium_is_sensitive_to_thrust():
    """The residual test can fail: 1 % more thrust accelerates the vehicle."""
    vehicle = Vehicle(CONFIGS["type2_n2_opt2"])
    q, qd, u = vehicle.equilibrium(0.0, 0.0, 0.4)
    assert vehicle.state_derivative(np.concatenate((q, qd)), 1.01 * u)[vehicle.n_q + 1] > 1e-3


# ------------------------------------------------------------------ the paper's N = 2 expressions
def paper_terms(params: VehicleParams, q: np.ndarray, qd: np.ndarray, u: np.ndarray):
    """M, h, g, Q of the paper's section II for N = 2, gamma = (0, pi), theta_l = 0.

    k_1i = d_i m_p, k_2i = I_p + d_i^2 m_p, k_3 = N m_p a^2 + I_b, k_4i = a d_i m_p,
    d_1 = c, d_2 = c (Type 1) or 0 (Type 2). The paper's "+-" are fixed by DESIGN.md's geometry:
    + for link 1 (on the body's +x side), - for link 2 (on its -x side), and Q_x = -sum f_i s_3i
    (thrust axis (-sin, cos)). Option 1's tau_a is an acceleration (DESIGN.md), not the paper's
    generalised torque, so its Q_theta_2 is 0.
    """
    p = params
    n = 2
    d = (p.c, 0.0 if p.vehicle_type == 2 else p.c)
    k1 = [di * p.m_p for di in d]
    k2 = [p.I_p + di * di * p.m_p for di in d]
    k3 = n * p.m_p * p.a ** 2 + p.I_b
    k4 = [p.a * di * p.m_p for di in d]
    sign = (1.0, -1.0)
    phi, th = q[2], q[3:]
    s3 = [math.sin(phi + t) for t in th]
    c3 = [math.cos(phi + t) for t in th]
    s, c = [math.sin(t) for t in th], [math.cos(t) for t in th]
    m_tot = p.m_b + n * p.m_p
    M = np.zeros((5, 5))
    M[0, 0] = M[1, 1] = m_tot
    M[2, 0] = sum(k1[i] * c3[i] for i in range(n))
    M[2, 1] = sum(k1[i] * s3[i] for i in range(n))
    for i in range(n):
        M[3 + i, 0], M[3 + i, 1] = k1[i] * c3[i], k1[i] * s3[i]
        M[3 + i, 2] = k2[i] + sign[i] * k4[i] * s[i]
        M[3 + i, 3 + i] = k2[i]
    M[2, 2] = sum(k2) + k3 + sum(n * sign[i] * k4[i] * s[i] for i in range(n))
    M = np.tril(M) + np.tril(M, -1).T
    w = [qd[2] + qd[3 + i] for i in range(n)]
    h = np.array([
        -sum(k1[i] * s3[i] * w[i] ** 2 for i in range(n)),
        sum(k1[i] * c3[i] * w[i] ** 2 for i in range(n)),
        sum(sign[i] * k4[i] * c[i] * qd[3 + i] * (2 * qd[2] + qd[3 + i]) for i in range(n)),
        *(-sign[i] * k4[i] * c[i] * qd[2] ** 2 for i in range(n)),
    ])
    g = np.array([0.0, p.g * m_tot, sum(p.g * k1[i] * s3[i] for i in range(n)), *(p.g * k1[i] * s3[i] for i in range(n))])
    thrust = u[:2]
    Q = np.zeros(5)
    Q[0] = -sum(thrust[i] * s3[i] for i in range(n))
    Q[1] = sum(thrust[i] * c3[i] for i in range(n))
    Q[2] = sum(sign[i] * p.a * thrust[i] * c[i] for i in range(n))
    Q[3] = -p.b_f * qd[3]
    if p.vehicle_type == 1:
        Q[4] = -p.b_f * qd[4]
    elif p.option == 2:
        Q[2] += p.a11 * u[2]
        Q[4] = p.a11 * u[2]
    return M, h, g, Q


@pytest.mark.parametrize("params", [VehicleParams(), VehicleParams(option=1), VehicleParams(vehicle_type=1, n_links=2)],
                         ids=["type2_opt2", "type2_opt1", "type1_n2"])
def test_n2_terms_equal_papers_expressions(params):
    vehicle = Vehicle(params)
    rng = np.random.default_rng(6)
    for _ in range(20):
        q, qd, u = random_state(vehicle, rng)
        M, h, g, Q = paper_terms(params, q, qd, u)
        np.testing.assert_allclose(vehicle.mass_matrix(q), M, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vehicle.coriolis(q, qd), h, rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(vehicle.gravity(q), g, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vehicle.generalized_force(q, qd, u), Q, rtol=1e-12, atol=1e-12)


def test_design_quotes_m33_and_q_phi():
    """DESIGN.md section 2: M_33 and Q_phi of Type 2, N = 2 (option 2)."""
    p = VehicleParams()
    vehicle = Vehicle(p)
    q, u = np.array([0.3, -0.2, 0.7, -1.1, 2.0]), np.array([30.0, 41.0, -3.0])
    m33 = p.I_b + 2 * p.I_p + 2 * p.a ** 2 * p.m_p + p.c ** 2 * p.m_p + 2 * p.a * p.c * p.m_p * math.sin(q[3])
    q_phi = p.a * u[0] * math.cos(q[3]) - p.a * u[1] * math.cos(q[4]) + p.a11 * u[2]
    assert vehicle.mass_matrix(q)[2, 2] == pytest.approx(m33, rel=1e-14)
    assert vehicle.generalized_force(q, np.zeros(5), u)[2] == pytest.approx(q_phi, rel=1e-14)


# ------------------------------------------------------------------ symbolic vs generated
@pytest.mark.parametrize("params", [VehicleParams(), VehicleParams(option=1), VehicleParams(vehicle_type=1, n_links=3)],
                         ids=["type2_opt2", "type2_opt1", "type1_n3"])
def test_symbolic_model_equals_generated_kernels(params):
    model = derive(params.config)
    vehicle = Vehicle(params)
    args = (*model.q, *model.qd, *model.u, *model.p)
    f = sp.lambdify(args, [model.M, model.h, model.g, model.Q, model.T, model.U], "numpy")
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, qd, u = random_state(vehicle, rng)
        M, h, g, Q, T, U = f(*q, *qd, *u, *params.vector())
        np.testing.assert_allclose(vehicle.mass_matrix(q), np.array(M, dtype=float), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vehicle.coriolis(q, qd), np.array(h, dtype=float).ravel(), rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(vehicle.gravity(q), np.array(g, dtype=float).ravel(), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vehicle.generalized_force(q, qd, u), np.array(Q, dtype=float).ravel(), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(vehicle.energy(q, qd), (T, U), rtol=1e-12)


# ------------------------------------------------------------------ parameters
@pytest.mark.parametrize("name", ["m_b", "m_p", "I_b", "I_p", "a", "b", "c", "a11", "g"])
@pytest.mark.parametrize("value", [0.0, -1.5])
def test_params_reject_non_positive(name, value):
    with pytest.raises(ValueError, match=rf"{name}.*{value}"):
        VehicleParams(**{name: value})


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("name", ["m_b", "I_p", "a", "b_f"])
def test_params_reject_non_finite(name, value):
    with pytest.raises(ValueError, match=rf"{name}.*{value}"):
        VehicleParams(**{name: value})


def test_params_reject_negative_friction_but_accept_zero():
    with pytest.raises(ValueError, match=r"b_f.*-0\.1"):
        VehicleParams(b_f=-0.1)
    assert VehicleParams(b_f=0.0).b_f == 0.0


@pytest.mark.parametrize("kwargs, pattern", [
    ({"vehicle_type": 1, "n_links": 0}, r"n_links.*0"),
    ({"vehicle_type": 2, "n_links": 1}, r"n_links.*1"),
    ({"vehicle_type": 2, "n_links": 9}, r"n_links.*9"),
    ({"vehicle_type": 2, "n_links": 2.5}, r"n_links.*2\.5"),
    ({"option": 3}, r"option.*3"),
    ({"option": 0}, r"option.*0"),
    ({"vehicle_type": 3}, r"vehicle_type.*3"),
    ({"gamma": (0.0,)}, r"gamma.*1"),
    ({"theta_l": (0.0, math.nan)}, r"theta_l.*nan"),
])
def test_params_reject_bad_structure(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        VehicleParams(**kwargs)


def test_perturbed_scales_and_validates():
    p = VehicleParams()
    assert p.perturbed(m_b=0.1, c=-0.2).m_b == pytest.approx(5.5)
    assert p.perturbed(m_b=0.1, c=-0.2).c == pytest.approx(0.4)
    with pytest.raises(ValueError, match=r"m_p.*-1"):
        p.perturbed(m_p=-1.5)
    with pytest.raises(ValueError, match="unknown"):
        p.perturbed(mass=0.1)


def test_default_is_table_one():
    p = VehicleParams()
    assert p.config == ModelConfig(2, 2, 2)
    assert (p.a, p.c, p.m_p, p.m_b, p.b_f, p.I_p, p.I_b, p.b, p.a11) == (0.5, 0.5, 2.0, 5.0, 0.9, 1.86e-3, 9.5e-3, 0.5, 0.1)
    assert p.m_tot == 9.0
