"""Where the parts of the vehicle are for a configuration q: joints, link CoMs, propellers, thrusts.

The same conventions as the equations of motion (DESIGN.md section 2,
:mod:`omnimav_fmu.derivation`): joint i sits on the body at body-frame point
a*(cos gamma_i, sin gamma_i); link i has absolute angle beta_i = phi + theta_i + theta_l_i and
axis e_i = (-sin beta_i, cos beta_i); its propeller is at joint + b*e_i and pushes f_i*e_i; its CoM
is at joint - d_i*e_i with d_i = c, except link N of Type 2, whose CoM is on its joint (d_N = 0).

Every function accepts one configuration, shape (N + 3,), or a batch, shape (K, N + 3), and
returns arrays with the same leading shape. Drawings and animations use these functions, so they
show exactly the vehicle that the model simulates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .params import VehicleParams


@dataclass(frozen=True)
class Geometry:
    """Positions of the vehicle's parts in the world frame (x right, y up) [m].

    Arrays have shape ``(..., N, 2)`` for per-link quantities and ``(..., 2)`` for the body,
    where ``...`` is the batch shape of the configuration.

    Attributes
    ----------
    body
        Body CoM (x, y).
    body_axes
        Body frame unit vectors x_b and y_b, shape (..., 2, 2): ``body_axes[..., 0, :]`` is x_b.
    joints
        Joint i on the body.
    axes
        Link axes e_i (unit vectors, the thrust directions).
    propellers
        Propeller i at joint + b*e_i.
    link_coms
        Link i's CoM at joint - d_i*e_i.
    beta
        Absolute link angles beta_i [rad], shape (..., N).
    """

    body: np.ndarray
    body_axes: np.ndarray
    joints: np.ndarray
    axes: np.ndarray
    propellers: np.ndarray
    link_coms: np.ndarray
    beta: np.ndarray

    def thrust_vectors(self, thrusts: ArrayLike) -> np.ndarray:
        """Thrust forces f_i*e_i [N], shape (..., N, 2).

        Parameters
        ----------
        thrusts
            f_1..f_N (for Type 2 the last is u_Ns), shape (..., N).
        """
        f = np.asarray(thrusts, dtype=float)
        return f[..., None] * self.axes


def com_offsets(params: VehicleParams) -> np.ndarray:
    """d_i, the distance from joint i to link i's CoM along -e_i [m], shape (N,)."""
    d = np.full(params.n_links, params.c)
    if params.vehicle_type == 2:
        d[-1] = 0.0
    return d


def geometry(params: VehicleParams, q: ArrayLike) -> Geometry:
    """The vehicle's parts for configuration(s) q = (x, y, phi, theta_1..theta_N).

    Parameters
    ----------
    params
        Vehicle (a, b, c, gamma, theta_l and the structure are used).
    q
        Shape (N + 3,) or (K, N + 3).

    Returns
    -------
    Geometry

    Raises
    ------
    ValueError
        If q does not have N + 3 entries along its last axis.
    """
    q = np.asarray(q, dtype=float)
    n = params.n_links
    if q.shape[-1] != n + 3:
        raise ValueError(f"q must have N + 3 = {n + 3} entries, got shape {q.shape}")
    body = q[..., 0:2]
    phi = q[..., 2]
    gamma = np.asarray(params.gamma)
    theta_l = np.asarray(params.theta_l)
    placement = phi[..., None] + gamma  # world angle of each joint seen from the body CoM
    joints = body[..., None, :] + params.a * np.stack([np.cos(placement), np.sin(placement)], axis=-1)
    beta = phi[..., None] + q[..., 3:] + theta_l
    axes = np.stack([-np.sin(beta), np.cos(beta)], axis=-1)
    c, s = np.cos(phi), np.sin(phi)
    body_axes = np.stack([np.stack([c, s], axis=-1), np.stack([-s, c], axis=-1)], axis=-2)
    return Geometry(
        body=body,
        body_axes=body_axes,
        joints=joints,
        axes=axes,
        propellers=joints + params.b * axes,
        link_coms=joints - com_offsets(params)[:, None] * axes,
        beta=beta,
    )


def thrusts_from_inputs(params: VehicleParams, u: ArrayLike) -> np.ndarray:
    """The N propeller thrusts f_1..f_N among the plant inputs u (DESIGN.md section 2).

    Type 1: u = (f_1..f_N); Type 2: u = (f_1..f_{N-1}, u_Ns, u_Nd or tau_a), and u_Ns is the
    thrust of link N. Shape (..., N).
    """
    u = np.asarray(u, dtype=float)
    return u[..., : params.n_links]


__all__ = ["Geometry", "com_offsets", "geometry", "thrusts_from_inputs"]
