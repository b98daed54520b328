"""Sampled-data closed loop against the continuous one: convergence order in h, largest stable h.

Run: ``.venv/bin/python benchmarks/sampled_order.py``. Prints

* the error of the sampled-data Sim 1 (communication step h, controller outputs held) against
  the continuous closed loop, max over the pose and the common sample times of [0, 5 s], for
  h = 40, 20, 10, 5 ms, and the observed order log2(err(2h) / err(h));
* the largest h at which the sampled loop is stable about Sim 1's target equilibrium (spectral
  radius of the one-step map's Jacobian = 1, bisection on h), and
* the largest h = 40 s / n at which Sim 1 itself still converges (bisection on n; converged:
  no singular configuration and |pose error| < 1e-3 over the last 5 s of 40 s).
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from omnimav_fmu.closed_loop import simulate_continuous, simulate_sampled
from omnimav_fmu.controller import FeedbackLinearizingController
from omnimav_fmu.scenarios import Scenario, scenarios
from omnimav_fmu.vehicle import Vehicle

#: Communication steps of the order measurement [s] (each half the one before).
ORDER_STEPS = (0.04, 0.02, 0.01, 0.005)

#: Horizon of the order measurement [s]: Sim 1's transient, where the sampling error is largest.
ORDER_HORIZON = 5.0

#: Horizon and final window [s] and tolerance [m, rad] of "Sim 1 converges at step h".
CONVERGENCE_HORIZON, CONVERGENCE_WINDOW, CONVERGENCE_TOL = 40.0, 5.0, 1e-3


def sampling_errors(vehicle: Vehicle, controller: FeedbackLinearizingController, scenario: Scenario,
                    steps: tuple[float, ...] = ORDER_STEPS, horizon: float = ORDER_HORIZON) -> np.ndarray:
    """Max |pose_sampled - pose_continuous| over the coarsest step's sample times, per step.

    Every step must divide the coarsest one (the first).
    """
    coarse = steps[0]
    times = np.arange(0.0, horizon + 0.5 * coarse, coarse)
    exact = simulate_continuous(vehicle, controller, scenario.reference, scenario.x0, horizon, t_eval=times)
    errors = []
    for h in steps:
        stride = int(round(coarse / h))
        run = simulate_sampled(vehicle, controller, scenario.reference, scenario.x0, h, horizon)
        errors.append(np.abs(run.x[::stride, :3] - exact.x[:, :3]).max())
    return np.array(errors)


def observed_orders(errors: np.ndarray) -> np.ndarray:
    """log2 of the ratio of consecutive errors (steps halving)."""
    return np.log2(errors[:-1] / errors[1:])


def spectral_radius(vehicle: Vehicle, controller: FeedbackLinearizingController, scenario: Scenario,
                    h: float, delta: float = 1e-6) -> float:
    """Spectral radius of the one-step sampled map's Jacobian at the target equilibrium.

    The map (x, z) -> (x, z) after one communication step is differentiated by central
    differences of :func:`simulate_sampled` over one step.
    """
    target = scenario.reference.evaluate(0.0)[:, 0]
    q, qd, _ = vehicle.equilibrium(*target)
    x_eq, z_eq = np.concatenate((q, qd)), controller.initial_state()
    state = np.concatenate((x_eq, z_eq))
    n = x_eq.size

    def step(s: np.ndarray) -> np.ndarray:
        run = simulate_sampled(vehicle, controller, scenario.reference, s[:n], h, h, z0=s[n:])
        return np.concatenate((run.x[-1], run.z[-1]))

    columns = [(step(state + delta * e) - step(state - delta * e)) / (2 * delta) for e in np.eye(state.size)]
    return float(np.abs(np.linalg.eigvals(np.column_stack(columns))).max())


def largest_stable_step(vehicle: Vehicle, controller: FeedbackLinearizingController, scenario: Scenario,
                        low: float, high: float, tol: float = 1e-4) -> float:
    """Bisection for the h where :func:`spectral_radius` crosses 1 (stable at ``low``, not at ``high``)."""
    if not (spectral_radius(vehicle, controller, scenario, low) < 1.0 <= spectral_radius(vehicle, controller, scenario, high)):
        raise ValueError(f"the spectral radius does not cross 1 between h = {low} and {high}")
    while high - low > tol:
        mid = 0.5 * (low + high)
        if spectral_radius(vehicle, controller, scenario, mid) < 1.0:
            low = mid
        else:
            high = mid
    return low


def converges(vehicle: Vehicle, controller: FeedbackLinearizingController, scenario: Scenario, h: float,
              horizon: float = CONVERGENCE_HORIZON) -> bool:
    """True if sampled Sim 1 at step ``h`` ends within CONVERGENCE_TOL over its last window."""
    run = simulate_sampled(vehicle, controller, scenario.reference, scenario.x0, h, horizon)
    if run.failure:
        return False
    errors = np.abs(run.pose_error(scenario.reference))[run.t >= horizon - CONVERGENCE_WINDOW]
    return bool(np.all(np.isfinite(errors)) and errors.max() < CONVERGENCE_TOL)


def largest_converging_step(vehicle: Vehicle, controller: FeedbackLinearizingController, scenario: Scenario,
                            low: float, high: float, horizon: float = CONVERGENCE_HORIZON) -> float:
    """Largest h = horizon / n in [low, high] at which Sim 1 converges (bisection on n).

    ``low`` must converge and ``high`` must not.
    """
    n_fine, n_coarse = math.ceil(horizon / low), math.floor(horizon / high)
    if not converges(vehicle, controller, scenario, horizon / n_fine, horizon):
        raise ValueError(f"Sim 1 does not converge at h = {horizon / n_fine}")
    if converges(vehicle, controller, scenario, horizon / n_coarse, horizon):
        raise ValueError(f"Sim 1 still converges at h = {horizon / n_coarse}")
    while n_fine - n_coarse > 1:
        mid = (n_fine + n_coarse) // 2
        if converges(vehicle, controller, scenario, horizon / mid, horizon):
            n_fine = mid
        else:
            n_coarse = mid
    return horizon / n_fine


def main(argv: list[str] | None = None) -> int:
    """Print the measured order and the largest stable and converging steps."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--low", type=float, default=0.05, help="a step at which Sim 1 converges [s]")
    parser.add_argument("--high", type=float, default=0.1, help="a step at which it does not [s]")
    args = parser.parse_args(argv)
    vehicle, controller = Vehicle(), FeedbackLinearizingController()
    sim1 = scenarios(vehicle)["sim1"]
    start = time.perf_counter()
    errors = sampling_errors(vehicle, controller, sim1)
    orders = observed_orders(errors)
    for h, err in zip(ORDER_STEPS, errors):
        print(f"h = {1e3 * h:5.1f} ms   max |pose_sampled - pose_continuous| over [0, {ORDER_HORIZON:g} s] = {err:.4e}")
    print("observed order per halving: " + ", ".join(f"{p:.3f}" for p in orders)
          + f"   (least-squares slope {np.polyfit(np.log(ORDER_STEPS), np.log(errors), 1)[0]:.3f})")
    h_stable = largest_stable_step(vehicle, controller, sim1, args.low, args.high)
    print(f"largest h with spectral radius < 1 at the target equilibrium: {1e3 * h_stable:.2f} ms")
    h_conv = largest_converging_step(vehicle, controller, sim1, args.low, args.high)
    print(f"largest h = {CONVERGENCE_HORIZON:g} s / n at which Sim 1 converges (|e| < {CONVERGENCE_TOL:g} over the "
          f"last {CONVERGENCE_WINDOW:g} s): {1e3 * h_conv:.3f} ms "
          f"(n = {round(CONVERGENCE_HORIZON / h_conv)}; n - 1 does not)")
    print(f"[{time.perf_counter() - start:.1f} s]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
