"""docs/paper.md, generated: the paper's claims one by one against what the project computes.

Each row says what the paper says (quoted: its numbers are the paper's), what the project
computes, whether they agree and why not where they differ. The project's numbers come from the
code when the page is generated: the cheap ones computed then (the structural analysis, the zero
dynamics, continuous closed loops; a few seconds in all), the robustness studies read from the
result files the studies wrote into ``docs/results/`` (:data:`STUDIES` gives the command that
regenerates each). ``omnimav docs`` writes the page, ``omnimav docs --check`` (and
``tests/commands/test_docs.py``) fails when the committed page and the code disagree.
"""
from __future__ import annotations

import csv
import difflib
import functools
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from omnimav_fmu import Vehicle, VehicleParams
from omnimav_fmu.analysis import (
    FULLY,
    NOT,
    allocation_determinant,
    analyze_equilibrium,
    extended_decoupling_matrix,
    hover_orientations,
    orientation_grid,
    servo_relative_degrees,
    zero_dynamics_field,
    zero_dynamics_jacobian,
)
from omnimav_fmu.closed_loop import simulate_continuous
from omnimav_fmu.controller import FeedbackLinearizingController, conditioning
from omnimav_fmu.params import PERTURBABLE, UNITS
from omnimav_fmu.scenarios import scenarios
from omnimav_fmu.zero_dynamics import zd1_params

from ..robustness.core import WHOLE_RUN_MARGIN

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "paper.md"
RESULTS = ROOT / "docs" / "results"

#: The committed study results the page reads: folder under docs/results -> the commands that
#: regenerate it (run from the repository root after ./build.sh).
STUDIES: dict[str, tuple[str, ...]] = {
    "paper-law": (
        "omnimav robustness ranges --out docs/results/paper-law",
        "omnimav robustness montecarlo --samples 500 --seed 1 --fresh --out docs/results/paper-law",
        "omnimav robustness disturbance --out docs/results/paper-law",
    ),
    "whole-run": ("omnimav robustness ranges --criterion whole-run --out docs/results/whole-run",),
    "integral": (
        "omnimav robustness ranges --set controller.integral_action=1 --out docs/results/integral",
        "omnimav robustness montecarlo --samples 300 --seed 1 --fresh --set controller.integral_action=1 "
        "--out docs/results/integral",
        "omnimav robustness disturbance --set controller.integral_action=1 --out docs/results/integral",
    ),
    "integral-whole-run": ("omnimav robustness ranges --criterion whole-run --set controller.integral_action=1 "
                           "--out docs/results/integral-whole-run",),
    "disturbance-h2.5ms": ("omnimav robustness disturbance --step 0.0025 --omegas 0 1 10 50 "
                           "--out docs/results/disturbance-h2.5ms",),
}

#: The paper's Table I, as printed (Delta p in %; its b_2 is our b_f).
PAPER_TABLE_I: dict[str, str] = {
    "a": "[-20.8 %, +21.1 %]", "c": "[-10.28 %, +141 %]", "m_p": "[-0.149 %, +2.74 %]",
    "m_b": "[-3.15 %, +0.149 %]", "b_f": "[-35 %, +7.15 %]", "I_p": "[-900 %, +900 %]", "I_b": "[-900 %, +900 %]",
}

#: The paper's section V text: m_tot [kg] and I_p [kg m^2] (Table I gives 9 kg and 1.86e-3).
PAPER_TEXT_M_TOT, PAPER_TEXT_I_P = 10.0, 0.002

#: The paper's Table II, as printed: Delta p [%] of the worst position and phi errors.
PAPER_TABLE_II: dict[str, tuple[str, str]] = {
    "a": ("-16.90", "4.22"), "c": ("122.82", "1.31"), "m_p": ("1.93", "1.03"), "m_b": ("-2.64", "-2.34"),
    "b_f": ("7.06", "-8.61"), "I_p": ("164.36", "80.52"), "I_b": ("-704.07", "42.79"),
}


@dataclass(frozen=True)
class Claim:
    """One row of the page.

    Attributes
    ----------
    claim
        Where in the paper (e.g. ``Prop. 1``).
    paper
        What the paper says.
    ours
        What the project computes.
    agreement
        ``yes``, ``no`` or ``partly``.
    why
        Why they differ (empty where they agree).
    """

    claim: str
    paper: str
    ours: str
    agreement: str
    why: str = ""


# ----------------------------------------------------------------------------- study results
def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a study's CSV file."""
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def table1(folder: str) -> dict[str, dict[str, str]]:
    """``{parameter: row}`` of ``docs/results/<folder>/table1.csv``."""
    return {r["parameter"]: r for r in read_rows(RESULTS / folder / "table1.csv")}


def _percent(value: float) -> str:
    """A relative perturbation in %: two decimals below 1 %, one above."""
    return f"{100 * value:.2f}" if abs(value) < 0.01 else f"{100 * value:.1f}"


def _range(row: Mapping[str, str]) -> str:
    lo, hi = float(row["delta_minus"]), float(row["delta_plus"])
    cap = lambda side: " (cap)" if row[f"capped_{side}"] == "True" else ""  # noqa: E731
    return f"[{_percent(lo)} %{cap('minus')}, +{_percent(hi)} %{cap('plus')}]"


def _width(row: Mapping[str, str]) -> float:
    return float(row["delta_plus"]) - float(row["delta_minus"])


def widening(folder: str, baseline: str = "paper-law") -> dict[str, float]:
    """Width of each range of ``folder``'s Table I over the ``baseline``'s."""
    ours, base = table1(folder), table1(baseline)
    return {p: _width(ours[p]) / _width(base[p]) for p in PERTURBABLE}


def table1_section() -> list[str]:
    """Table I side by side: the paper's, ours under both criteria, and with integral action (a column
    whose study was not run shows "-")."""
    columns = [("paper-law", "final-lap"), ("whole-run", "whole-run"), ("integral", "integral action, final-lap"),
               ("integral-whole-run", "integral action, whole-run")]
    tables = {folder: table1(folder) for folder, _ in columns if (RESULTS / folder / "table1.csv").is_file()}
    ratios = [(folder, base) for folder, base in (("integral", "paper-law"), ("integral-whole-run", "whole-run"))
              if folder in tables and base in tables]
    lines = ["| p | nominal | paper | " + " | ".join(label for _, label in columns) + " | widening by integral action "
             "(final-lap, whole-run) |", "|---" * (4 + len(columns)) + "|"]
    nominal = VehicleParams()
    for p in PERTURBABLE:
        cells = [_range(tables[folder][p]) if folder in tables else "-" for folder, _ in columns]
        factors = ", ".join(f"x{widening(folder, base)[p]:.3g}" for folder, base in ratios) or "-"
        lines.append(f"| {p} | {getattr(nominal, p):g} {UNITS[p]} | {PAPER_TABLE_I[p]} | " + " | ".join(cells)
                     + f" | {factors} |")
    return lines


def caption(folder: str, name: str) -> str:
    """The first line of a study's table (what it counted), e.g. of ``table2.md``."""
    return (RESULTS / folder / name).read_text(encoding="utf-8").splitlines()[0]


def table2_section() -> list[str]:
    """Table II side by side: the paper's worst cases and ours, without and with integral action."""
    studies = {folder: {r["row"]: r for r in read_rows(RESULTS / folder / "table2.csv")} for folder in ("paper-law", "integral")}
    lines = [f"Ours: {caption('paper-law', 'table2.md')}", "",
             f"Integral action (over its own, wider Table I ranges): {caption('integral', 'table2.md')}", "",
             "| | paper: worst pos. / phi | ours: worst pos. / phi | integral action: worst pos. / phi |", "|---|---|---|---|"]
    for p in PERTURBABLE:
        cells = [f"{float(studies[f][f'Delta {p}']['worst_pos']):+.2f} % / {float(studies[f][f'Delta {p}']['worst_phi']):+.2f} %"
                 for f in ("paper-law", "integral")]
        lines.append(f"| Delta {p} | {PAPER_TABLE_II[p][0]} % / {PAPER_TABLE_II[p][1]} % | {cells[0]} | {cells[1]} |")
    for label, unit in (("E_pos (whole run)", "m"), ("E_phi (whole run)", "rad")):
        key = "worst_pos" if "pos" in label else "worst_phi"
        cells = [f"{float(studies[f][label][key]):.4g} {unit}" for f in ("paper-law", "integral")]
        lines.append(f"| {label} | (Fig. 4) | {cells[0]} | {cells[1]} |")
    return lines


def disturbance_rows(folder: str) -> dict[float, dict[str, str]]:
    """``{omega: row}`` of ``docs/results/<folder>/disturbance.csv``."""
    return {float(r["omega"]): r for r in read_rows(RESULTS / folder / "disturbance.csv")}


def fig5_section() -> list[str]:
    """Fig. 5 side by side: A_max and the final-lap error it leaves, without and with integral action."""
    paper, integral, fine = (disturbance_rows(f) for f in ("paper-law", "integral", "disturbance-h2.5ms"))
    lines = ["| omega [rad/s] | A_max | final-lap pos. err. at A_max | A_max, integral action | final-lap pos. err. "
             "at A_max, integral action | A_max at h = 2.5 ms (paper's law) |", "|---|---|---|---|---|---|"]
    for omega, row in paper.items():
        other = integral[omega]
        h = f"{float(fine[omega]['a_max']):.4g}" if omega in fine else "-"
        lines.append(f"| {omega:g} | {float(row['a_max']):.4g} | {float(row['limit_final_pos']):.3g} m | "
                     f"{float(other['a_max']):.4g} | {float(other['limit_final_pos']):.3g} m | {h} |")
    return lines


# ----------------------------------------------------------------------------- computed claims
#: Equilibrium body angles of the structural claims [deg] (+-90 included).
ANGLES_DEG: tuple[float, ...] = tuple(float(a) for a in range(-180, 180, 30)) + (-90.0, 90.0, 60.0)


def _angles_text(angles: Sequence[float]) -> str:
    return ", ".join(f"{a:g}" for a in sorted(set(angles))) + " deg" if angles else "none"


def _analyses(params: VehicleParams) -> list:
    vehicle = Vehicle(params)
    hover = hover_orientations(vehicle, orientation_grid(10.0))
    return [analyze_equilibrium(vehicle, math.radians(a), hover) for a in sorted(set(ANGLES_DEG))]


@functools.cache
def structural_claims() -> tuple[Claim, ...]:
    """Prop. 1 and Theorem 1 at the equilibria of :data:`ANGLES_DEG` (computed once per process, as
    the other claims computed from the model)."""
    type1 = _analyses(VehicleParams(vehicle_type=1, n_links=3))
    type2 = _analyses(VehicleParams())
    angles = sorted(set(ANGLES_DEG))
    not_fully = [a for a, r in zip(angles, type2) if r.omni.classification != FULLY]
    rank1 = [a for a, r in zip(angles, type2) if r.plant_rank != 2]
    no_vector = [a for a, r in zip(angles, type2) if not r.extended.vector]
    degrees = sorted({r.extended.degrees for r in type2 if r.extended.vector})
    claims = [
        Claim("Prop. 1, Type 1", "not omnidirectional at any equilibrium: dW/du is rank-deficient (no lateral force)",
              f"Type 1, N = 3, at {len(type1)} equilibria ({_angles_text(angles)}): rank dW/du "
              f"{sorted({r.wrench_rank for r in type1})}, classified '{NOT}' at "
              f"{sum(r.omni.classification == NOT for r in type1)}/{len(type1)}", "yes"),
        Claim("Prop. 1, Type 2", "fully omnidirectional at every equilibrium except phi_d = pi/2 (det F_a = 0)",
              f"Type 2, N = 2, option 2: fully omnidirectional at {len(type2) - len(not_fully)}/{len(type2)} "
              f"equilibria, not at {_angles_text(not_fully)} (rank F_a "
              f"{sorted({r.omni.allocation_rank for a, r in zip(angles, type2) if a in not_fully})}); zero-moment "
              f"hover feasible at {type2[0].omni.hover_fraction:.0%} of a 10 deg orientation grid", "partly",
              "cos(theta_1) = cos(phi_d) vanishes at both +-90 deg; the paper names only +90 deg"),
        Claim("Theorem 1, Type 1", "neither statically nor dynamically I/O linearisable: D rank 2 at equilibria, "
              "higher nearby (variable rank)",
              f"rank dy''/du {sorted({r.plant_rank for r in type1})} at every equilibrium, "
              f"{sorted({r.plant_rank_nearby for r in type1})} at nearby states; vector relative degree at "
              f"{sum(r.plant.vector for r in type1)}/{len(type1)}", "yes"),
        Claim("Theorem 1, Type 2 plant", "D = (D_3xN 0): rank 2, constant near the equilibria",
              f"rank dy''/du = 2 at every equilibrium but {_angles_text(rank1)}, where it is "
              f"{sorted({r.plant_rank for a, r in zip(angles, type2) if a in rank1})}", "partly",
              "at +-90 deg both thrust lines pass through the body's CoM"),
        Claim("Theorem 1, extended system (option 2)", "vector relative degree summing to 12 with the 4-state "
              "extension; 2-D internal dynamics; D full rank for u_Ns != 0 and phi_d != pi/2",
              f"relative degrees {degrees} (sum {sum(degrees[0])}) at {len(type2) - len(no_vector)}/{len(type2)} "
              f"equilibria, internal dimension {sorted({r.extended.internal_dimension for r in type2 if r.extended.vector})}; "
              f"none at {_angles_text(no_vector)}; " + _conditioning_text(), "yes"),
    ]
    return (*claims, servo_claim(), allocation_claim())


def _conditioning_text() -> str:
    controller = FeedbackLinearizingController()
    vehicle = controller.vehicle
    parts = []
    for deg in (0.0, 60.0, 89.0):
        q, qd, _ = vehicle.equilibrium(0.0, 0.0, math.radians(deg))
        x, z = np.concatenate((q, qd)), controller.initial_state()
        condition, _ = conditioning(x, z, extended_decoupling_matrix(vehicle, x, z), controller.column_scale)
        parts.append(f"{condition:.2g} at {deg:g} deg")
    return "1/cond(D) " + ", ".join(parts)


def servo_claim() -> Claim:
    """Option 1's relative degrees, with and without the servo's reaction torque."""
    found = servo_relative_degrees(VehicleParams(option=1), (0.0, 30.0, 60.0, -45.0))
    text = "; ".join(f"{d} at phi_d = {a:g} deg" for a, d in found.actual.items())
    reaction = ", ".join(f"{r:.3g}" for r in found.reaction.values())
    negligible = sorted(set(found.negligible.values()))
    return Claim("Relative degrees, option 1 (servo)", "the same extension and law as option 2; \"Option 1 has an "
                 "almost identical response\"; the servo's link N is assumed of negligible mass",
                 f"extended system: {text}: no vector relative degree (tau_a reaches y'' through the servo's "
                 f"reaction torque on the body: largest |d y''/d tau_a| {reaction} at those angles); with link N's "
                 f"inertia negligible (I_p x {found.negligible_factor:g}): {', '.join(map(str, negligible))}", "partly",
                 "exact only under the paper's negligible link-N mass assumption; the controller treats tau_a "
                 "like u_Nd (omnimav_fmu.controller); the Fig. 2 row shows what it costs")


def allocation_claim() -> Claim:
    """det F_a against the paper's form, at random configurations and thrusts."""
    vehicle = Vehicle()
    rng = np.random.default_rng(0)
    ratios = []
    for _ in range(20):
        q, _, u = vehicle.equilibrium(0.0, 0.0, rng.uniform(-1.2, 1.2))
        q[3:] += rng.uniform(-0.5, 0.5, 2)
        u = np.array([rng.uniform(10, 60), rng.uniform(5, 60), rng.uniform(-5, 5)])
        ratios.append(allocation_determinant(vehicle, q, u) / (u[1] * math.cos(q[3])))
    ratios = np.array(ratios)
    return Claim("det F_a (Prop. 1 proof)", "det F_a = -l_3 c_4 u_Ns / (l_2 c_4^2 + l_1), l_i > 0",
                 f"det F_a / (u_Ns cos(theta_1)) = {ratios.mean():.6g} at 20 random states (relative spread "
                 f"{np.ptp(ratios) / abs(ratios.mean()):.1e}): a constant k > 0, no denominator", "partly",
                 "same zero set (cos(theta_1) = 0 or u_Ns = 0); the opposite sign follows DESIGN.md's sign of u_Nd; "
                 "the paper's rational form is that of det D of the extended system")


@functools.cache
def zero_dynamics_claims() -> tuple[Claim, ...]:
    """ZD1 (no friction, CoM on the joint) and ZD2 (nominal) at phi_d = 60 deg."""
    pose = (10.0, 8.0, math.pi / 3)
    nominal = Vehicle()
    eig2 = np.linalg.eigvals(zero_dynamics_jacobian(nominal, pose))
    p = nominal.params
    grid = [(-pose[2] + a, r) for a in (-0.4, 0.0, 0.3) for r in (-0.5, 0.2)]
    pendulum = max(abs(zero_dynamics_field(nominal, eta, pose)[1]
                       + (p.m_p * p.g * p.c * math.sin(pose[2] + eta[0]) + p.b_f * eta[1]) / (p.I_p + p.m_p * p.c ** 2))
                   for eta in grid)
    zd1 = Vehicle(zd1_params())
    accel = max(abs(zero_dynamics_field(zd1, eta, pose)[1]) for eta in grid)
    eig1 = np.linalg.eigvals(zero_dynamics_jacobian(zd1, pose))
    return (
        Claim("ZD1", "no joint friction and link 1's CoM on its joint: eta_2' = l (c_4 - cos phi_d), unstable for "
              "any phi_d",
              f"b_f = 0, c = 1e-12 m: |theta_1''| <= {accel:.1e} rad/s^2 over a grid of (theta_1, theta_1'); "
              f"eigenvalues {_eig(eig1)}: a double integrator, every (theta_1, 0) at rest, any theta_1' drifts",
              "partly", "unstable (not asymptotically stable) as the paper says, but not its form: the thrust acts "
              "along link 1 through its joint, so with no CoM offset nothing acts on theta_1"),
        Claim("ZD2 (Fig. 2 g, h)", "the nominal zero dynamics converge to (-phi_d, 0) (shown numerically)",
              f"eigenvalues at (-phi_d, 0), phi_d = 60 deg: {_eig(eig2)}; the field equals the damped pendulum "
              f"-(m_p g c sin(phi_d + theta_1) + b_f theta_1') / (I_p + m_p c^2) to {pendulum:.1e} rad/s^2",
              "yes", "it converges; the paper's rational form ZD2 is not what the model gives (a damped pendulum "
              "about a fixed point)"),
    )


def _eig(values: np.ndarray) -> str:
    """Eigenvalues for the page: a conjugate pair as ``a +- bj``."""
    if len(values) == 2 and abs(values[0].imag) > 0 and np.isclose(values[0], np.conj(values[1])):
        return f"{values[0].real:.4g} +- {abs(values[0].imag):.4g}j"
    return ", ".join(f"{v.real:.4g}" for v in values)


@functools.cache
def simulation_claim() -> Claim:
    """Fig. 2: Sim 1 of both options in the continuous closed loop (exact model)."""
    results = {}
    for option in (2, 1):
        params = VehicleParams(option=option)
        plant, controller = Vehicle(params), FeedbackLinearizingController(params)
        scenario = scenarios(plant)["sim1"]
        t = np.linspace(0.0, 20.0, 401)
        results[option] = (scenario, simulate_continuous(plant, controller, scenario.reference, scenario.x0, 20.0, t,
                                                         rtol=1e-9, atol=1e-9))
    final = {o: float(np.abs(r.pose_error(s.reference)[-1]).max()) for o, (s, r) in results.items()}
    difference = float(np.abs(results[2][1].x[:, :3] - results[1][1].x[:, :3]).max())
    return Claim("Fig. 2 (Sim 1)", "regulates the pose from hover at the origin to (10 m, 8 m, 60 deg); option 1 "
                 "has an almost identical response",
                 f"continuous closed loop, 20 s: final pose error {final[2]:.1e} (option 2), {final[1]:.1e} (option 1); "
                 f"largest pose difference between the options over the run {difference:.2g} (m, rad)", "yes",
                 "")


def parameter_claims() -> tuple[Claim, ...]:
    """The paper's own parameter inconsistencies."""
    return (from_results(mass_claim, "m_tot (section V)"), from_results(inertia_claim, "I_p (section V)"))


def mass_claim() -> Claim:
    p, ranges = VehicleParams(), table1("paper-law")
    heavier = PAPER_TEXT_M_TOT / p.m_tot - 1.0
    return Claim("m_tot (section V)", f"m_tot = {PAPER_TEXT_M_TOT:g} kg (text); Table I: m_b = 5 kg, m_p = 2 kg",
                 f"m_tot = m_b + N m_p = {p.m_tot:g} kg from Table I (used throughout); the text's total mass is "
                 f"{100 * heavier:+.1f} %, beyond our mass ranges (m_b: {_range(ranges['m_b'])})", "no",
                 "the text and Table I disagree; DESIGN.md fixes Table I")


def inertia_claim() -> Claim:
    p, ranges = VehicleParams(), table1("paper-law")
    delta = PAPER_TEXT_I_P / p.I_p - 1.0
    inside = float(ranges["I_p"]["delta_minus"]) <= delta <= float(ranges["I_p"]["delta_plus"])
    return Claim("I_p (section V)", f"I_p = {PAPER_TEXT_I_P:g} kg m^2 (text); Table I: 1.86e-3 kg m^2",
                 f"Table I's {p.I_p:g} used; the text's value is Delta I_p = {100 * delta:+.1f} %, "
                 f"{'inside' if inside else 'outside'} our I_p range {_range(ranges['I_p'])}", "no",
                 "the text and Table I disagree" + ("; inside the range, so immaterial to the results" if inside else ""))


def table1_final_claim() -> Claim:
    final = table1("paper-law")
    return Claim("Table I, final-lap criterion", "ranges for stable, non-singular tracking; m_b "
                 f"{PAPER_TABLE_I['m_b']}, m_p {PAPER_TABLE_I['m_p']} (all: section below)",
                 f"m_b {_range(final['m_b'])}, m_p {_range(final['m_p'])} (all: section below)", "partly",
                 "a mass error leaves a steady offset ~ (k_2/k_0) g dm/m_tot that the final-lap bound sees "
                 "symmetrically; the paper's lopsided mass ranges come from its whole-run measure (next row)")


def table1_whole_run_claim() -> Claim:
    whole = table1("whole-run")
    return Claim("Table I, whole-run criterion", "the same table; its error measure is the L-infinity error over "
                 f"the whole run (E_pos, E_phi); m_b {PAPER_TABLE_I['m_b']}, m_p {PAPER_TABLE_I['m_p']}",
                 f"whole-run position peak within {100 * WHOLE_RUN_MARGIN:g} % above the nominal run's: "
                 f"m_b {_range(whole['m_b'])}, m_p {_range(whole['m_p'])}", "partly",
                 "the lopsided m_b range is reproduced: the reference starts moving at 0.5 m/s, so a heavier "
                 "vehicle sinks further at the start; our m_p range is lopsided the same way, the mirror image of "
                 "the paper's m_p row (which looks sign-flipped)")


def _count(text: str) -> str:
    """"N admissible of M samples" from a Table II caption."""
    match = re.search(r"among the (\d+) admissible samples of (\d+)", text)
    return f"{match.group(1)} admissible of {match.group(2)} samples" if match else "samples"


def table2_claim() -> Claim:
    mc = {r["row"]: r for r in read_rows(RESULTS / "paper-law" / "table2.csv")}
    return Claim("Table II", "worst cases of 1000 uniform samples; position: Delta m_p +1.93 %, Delta m_b -2.64 %",
                 f"{_count(caption('paper-law', 'table2.md'))}: worst position error "
                 f"{float(mc['E_pos (whole run)']['worst_pos']):.4g} m at Delta m_p "
                 f"{float(mc['Delta m_p']['worst_pos']):+.2f} %, Delta m_b {float(mc['Delta m_b']['worst_pos']):+.2f} % "
                 "(all: section below)", "partly", "both masses matter most; our ranges (hence samples) differ")


def fig5_claim() -> Claim:
    fig5, fine = disturbance_rows("paper-law"), disturbance_rows("disturbance-h2.5ms")
    hold = max(abs(float(fine[w]["a_max"]) / float(fig5[w]["a_max"]) - 1.0) for w in fine)
    slow, fast = min(fig5), max(fig5)
    common = {w: float(r["common_final_pos"]) for w, r in fig5.items()}
    return Claim("Fig. 5", "the largest disturbance before a singular configuration rises with frequency; slow "
                 "disturbances leave a steady error, fast ones are rejected",
                 f"A_max {float(fig5[slow]['a_max']):.3g} (omega = {slow:g}) to {float(fig5[fast]['a_max']):.3g} "
                 f"(omega = {fast:g} rad/s); at a common amplitude the final-lap error falls from {common[slow]:.3g} m "
                 f"to {common[fast]:.3g} m", "yes",
                 f"the amplitudes depend on the controller's outputs being held over a communication step: A_max "
                 f"at h = 2.5 ms differs from h = 10 ms by up to {100 * hold:.0f} %")


def integral_claim() -> Claim:
    widths = widening("integral")
    fig5, integral5 = disturbance_rows("paper-law"), disturbance_rows("integral")
    slow = min(fig5)
    return Claim("Discussion: robust control left as future work", "the masses are the sensitive parameters; "
                 "a constant disturbance leaves a steady error",
                 f"integral action (controller.integral_action = true, beyond the paper) widens the final-lap mass "
                 f"ranges x{widths['m_b']:.3g} (m_b) and x{widths['m_p']:.3g} (m_p); constant disturbance: final-lap "
                 f"error at A_max {float(integral5[slow]['limit_final_pos']):.3g} m (paper's law: "
                 f"{float(fig5[slow]['limit_final_pos']):.3g} m)", "-", "beyond the paper")


def _missing(exc: FileNotFoundError) -> str:
    """The missing file, relative to the repository when it is in it."""
    path = Path(exc.filename)
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def from_results(build: Callable[[], Claim], claim: str) -> Claim:
    """``build()``, or a row saying which result file is missing (the page stays generated)."""
    try:
        return build()
    except FileNotFoundError as exc:
        return Claim(claim, "", f"not computed: {_missing(exc)} is missing (see the commands at the end)", "-")


def study_claims() -> tuple[Claim, ...]:
    """Table I under both criteria, Table II, Fig. 5 and the integral action (from docs/results)."""
    return tuple(from_results(build, claim) for build, claim in (
        (table1_final_claim, "Table I, final-lap criterion"), (table1_whole_run_claim, "Table I, whole-run criterion"),
        (table2_claim, "Table II"), (fig5_claim, "Fig. 5"), (integral_claim, "Discussion: robust control left as future work"),
    ))


def study_section(title: str, build: Callable[[], list[str]], intro: str = "") -> list[str]:
    """A side-by-side section (after ``intro``), or a line saying which result file is missing."""
    try:
        body = build()
    except FileNotFoundError as exc:
        body = [f"Not computed: {_missing(exc)} is missing (see the commands at the end)."]
    return ["", f"## {title}", "", *([intro, ""] if intro else []), *body]


#: The rows of the page, in order (each a function computing its claims).
SECTIONS: tuple[Callable[[], Sequence[Claim]], ...] = (
    structural_claims, zero_dynamics_claims, lambda: (simulation_claim(),), study_claims, parameter_claims,
)


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def generate() -> str:
    """The page's text."""
    claims = [c for section in SECTIONS for c in section()]
    lines = [
        "# The paper, claim by claim",
        "",
        "Generated by `omnimav docs` (harness/docs/paper.py); do not edit. \"Paper\" quotes the paper "
        "(its numbers are the paper's); \"ours\" is computed by the code when the page is generated, or read "
        "from the study results in `docs/results/` (regenerated by the commands at the end).",
        "",
        "| claim | paper | ours | agree | why they differ |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {_cell(c.claim)} | {_cell(c.paper)} | {_cell(c.ours)} | {c.agreement} | {_cell(c.why)} |" for c in claims]
    lines += study_section("Table I side by side", table1_section,
                           "Each parameter perturbed alone in the plant; ranges of Delta p. Final-lap: stable and "
                           "non-singular by the final-lap errors; whole-run: the whole-run L-infinity position error "
                           f"within {100 * WHOLE_RUN_MARGIN:g} % above the nominal run's peak. Widening: width of the "
                           "range with integral action over the paper's law's.")
    lines += study_section("Table II side by side", table2_section)
    lines += study_section("Fig. 5 side by side", fig5_section)
    lines += ["", "## Regenerating the study results", ""]
    for folder, commands in STUDIES.items():
        lines.append(f"- `docs/results/{folder}/`: " + "; ".join(f"`{c}`" for c in commands))
    return "\n".join(lines) + "\n"


def write(path: Path = PAGE) -> Path:
    """Write the page."""
    path.write_text(generate(), encoding="utf-8")
    return path


def differences(path: Path = PAGE) -> list[str]:
    """Unified diff of the committed page against a fresh one (empty: up to date)."""
    current = path.read_text(encoding="utf-8").splitlines() if path.is_file() else []
    return list(difflib.unified_diff(current, generate().splitlines(), str(path), "generated", lineterm=""))
