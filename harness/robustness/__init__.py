"""Robustness studies of the paper's section V-B as co-simulations of the FMUs, on dask.distributed.

Studies (one module each, ``omnimav robustness ...``):

* :mod:`.ranges` -- each of the 7 parameters perturbed alone in the plant, the largest
  Delta_p per sign (bisection) for which circle tracking stays *admissible*: Table I, Fig. 3.
* :mod:`.montecarlo` -- combined perturbations uniform over those ranges, worst-case
  L-infinity errors: Table II, Fig. 4. Samples are saved as they finish; a study resumes.
* :mod:`.disturbance` -- d(t) = A sin(omega t + psi) in each pose acceleration; the largest A
  per frequency before a singular configuration and the error it leaves: Fig. 5.

Every probe is one co-simulation of the SSP's FMUs (:func:`.core.simulate`) run as a Dask
task (:mod:`.cluster`); the criteria (completed, finite, non-singular, stable, admissible) are
defined in :mod:`.core`.
"""
