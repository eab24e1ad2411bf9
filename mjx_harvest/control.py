"""Operational Space Control (OSC) as pure JAX functions of an MJX model and data.

The law is the harvest paper's eq. 2 and 3 (DESIGN.md §3.1)::

    tau = M Jbar xdd_ref + g(q) + (I - J^T Jbar^T) tau_null
    xdd_ref = kp (x_des - x) - kd xdot            (desired velocity and acceleration zero)
    Jbar = M^-1 J^T Lambda,  Lambda = (J M^-1 J^T + damping I)^-1

with J the 3 x nv translational Jacobian of a site, Coriolis neglected and full gravity
compensation. ``M Jbar = J^T Lambda``, which is how it is computed. Every function reads
only fields that ``mjx.forward`` (or the forward pass inside ``mjx.step``) has filled in:
after ``mjx.step`` they describe the state before that step's integration, one physics step
old, as a real 1 kHz controller sees its robot.
"""

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from mjx_harvest import small_linalg

# Tikhonov damping of J M^-1 J^T [m^2 / (kg m^2)] so that Lambda stays finite at
# singularities; away from them it changes Lambda by about 1e-6 relative.
DEFAULT_SINGULAR_DAMPING = 1e-6


def ancestor_dof_mask(m: mjx.Model, body_id: int) -> np.ndarray:
    """[nv] bool: the dofs that move ``body_id`` (those of the body and its ancestors)."""
    chain = set()
    body = int(body_id)
    while body > 0:
        chain.add(body)
        body = int(m.body_parentid[body])
    return np.isin(np.asarray(m.dof_bodyid), list(chain))


def site_jacobian(m: mjx.Model, d: mjx.Data, site_id: int) -> jax.Array:
    """[3, nv] translational Jacobian of site ``site_id`` (m/s per unit dof velocity)."""
    body_id = int(m.site_bodyid[site_id])
    root_com = d.subtree_com[int(m.body_rootid[body_id])]
    offset = d.site_xpos[site_id] - root_com
    jacp = d.cdof[:, 3:] + jnp.cross(d.cdof[:, :3], offset)
    return (jacp * ancestor_dof_mask(m, body_id)[:, None]).T


def gravity_torque(m: mjx.Model, d: mjx.Data) -> jax.Array:
    """[nv] generalized force g(q) that holds the model still against gravity.

    Equals MuJoCo's ``qfrc_bias`` at zero velocity. For dof j of body b, gravity acts on the
    subtree of b with force F = m_subtree * gravity at the subtree's centre of mass, and
    the dof's motion axis ``cdof`` (expressed at the kinematic root's centre of mass c)
    picks up cdof_lin . F + cdof_rot . ((com_b - c) x F); g is minus that.
    """
    force = m.body_subtreemass[:, None] * m.opt.gravity  # [nbody, 3] N
    root_com = d.subtree_com[np.asarray(m.body_rootid)]
    torque = jnp.cross(d.subtree_com - root_com, force)  # [nbody, 3] N m
    dof_body = np.asarray(m.dof_bodyid)
    generalized = jnp.sum(d.cdof[:, :3] * torque[dof_body], axis=1) + jnp.sum(
        d.cdof[:, 3:] * force[dof_body], axis=1
    )
    return -generalized


def task_space_inertia(m: mjx.Model, d: mjx.Data, jac: jax.Array, damping: float) -> tuple:
    """Lambda [3, 3] (kg) and M^-1 J^T [nv, 3] for the translational Jacobian J [3, nv].

    The factorisation and solves are unrolled (``small_linalg``) so that, batched, they
    fuse into the step instead of becoming batched cuBLAS calls.
    """
    lower = small_linalg.cholesky(mjx.full_m(m, d))
    minv_jt = small_linalg.cho_solve(lower, jac.T)
    lambda_inv = jac @ minv_jt + damping * jnp.eye(3, dtype=jac.dtype)
    return small_linalg.inverse_3x3(lambda_inv), minv_jt


def osc_torque(
    m: mjx.Model,
    d: mjx.Data,
    site_id: int,
    x_des: jax.Array,
    tau_null: jax.Array,
    kp: jax.Array,
    kd: jax.Array,
    *,
    coriolis: bool = False,
    damping: float = DEFAULT_SINGULAR_DAMPING,
) -> jax.Array:
    """Joint torques [nv] (N m) of the OSC law driving site ``site_id`` to ``x_des``.

    Args:
      m, d: MJX model and data, d forwarded (``mjx.forward`` or after ``mjx.step``).
      site_id: static index of the controlled site.
      x_des: [3] target position of the site in the world frame (m).
      tau_null: [nv] torques projected into the dynamically consistent null space (N m).
      kp: scalar or [3] stiffness (1/s^2); kd: scalar or [3] damping (1/s), e.g. 2 sqrt(kp).
      coriolis: also compensate Coriolis and centrifugal forces (uses ``d.qfrc_bias``);
        off by default, as in the paper.
      damping: Tikhonov damping of J M^-1 J^T that keeps Lambda finite at singularities.
    """
    jac = site_jacobian(m, d, site_id)
    lam, minv_jt = task_space_inertia(m, d, jac, damping)
    xdd_ref = kp * (x_des - d.site_xpos[site_id]) - kd * (jac @ d.qvel)
    tau_task = jac.T @ (lam @ xdd_ref)
    jbar_t_tau = lam @ (minv_jt.T @ tau_null)  # Jbar^T tau_null, [3]
    tau_null_projected = tau_null - jac.T @ jbar_t_tau
    compensation = d.qfrc_bias if coriolis else gravity_torque(m, d)
    return tau_task + compensation + tau_null_projected
