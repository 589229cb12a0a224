"""The torque as a linear function of what a description leaves out: the payload's and the drives' parameters.

For a fixed-base robot the joint torque is linear in each body's ten inertial parameters, and a joint's drive
adds terms linear in its own:

    τ = τ_known(q, q̇, q̈) + Y_payload(q, q̇, q̈) π + diag(q̈) a + diag(q̇) b + diag(tanh(q̇ / ε)) F

* π: the last moving body's ten inertial parameters in Pinocchio's order
  (``pin.Inertia.toDynamicParameters``: m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz, the
  rotational inertia taken about the body's joint frame): the link and whatever it carries, the payload;
  its columns are the last ten of Pinocchio's ``computeJointTorqueRegressor``;
* a, b, F per joint: armature (rotor inertia) [kg·m² or kg], viscous damping [N·m·s/rad or N·s/m] and
  Coulomb friction [N·m or N], the sign smoothed over ε (``FRICTION_SMOOTHING``; ε = 0: the sign itself);
* τ_known: every other body as the description states it (RNEA of the model with the last body's inertia and
  every armature set to zero).

With ``links``, every body's ten parameters are unknowns (the regressor of the whole robot, the payload's
columns last): what identification then finds are the robot's base parameters, the description only their prior.

A branched tree (a humanoid's torso with two hands) has no one last link: its regressor has the drive columns
only. Everything here takes and returns NumPy arrays; ``pin.Data`` stays inside.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..model import RobotModel

#: ε of the Coulomb columns' tanh(q̇ / ε) [rad/s or m/s]: below the velocities an excitation crosses zero with.
FRICTION_SMOOTHING = 1e-2
#: The names of a body's ten inertial parameters, in Pinocchio's order.
INERTIAL_NAMES = ("m", "mc_x", "mc_y", "mc_z", "I_xx", "I_xy", "I_yy", "I_xz", "I_yz", "I_zz")
DRIVE_TERMS = ("armature", "damping", "friction")


class ParameterLayout(NamedTuple):
    """Where each group sits in the parameter vector θ = [π of each link identified (10 each, the payload last) |
    a (nv) | b (nv) | F (nv)]."""

    bodies: tuple[slice, ...]
    body_joints: tuple[str, ...]
    payload: slice
    armature: slice
    damping: slice
    friction: slice
    names: tuple[str, ...]

    @property
    def size(self) -> int:
        """Number of parameters."""
        return len(self.names)

    @property
    def has_payload(self) -> bool:
        """Whether θ holds the last body's ten parameters."""
        return self.payload.stop > self.payload.start

    @property
    def drives(self) -> slice:
        """The drive terms (after every body's parameters)."""
        return slice(self.armature.start, self.friction.stop)


def layout_of(dof_names: tuple[str, ...], payload: bool, links: tuple[str, ...] = ()) -> ParameterLayout:
    """The layout for joints ``dof_names``: the bodies of the joints ``links`` (other than the last), then with
    (``payload``) or without the last body's ten parameters, then the drive terms."""
    nv = len(dof_names)
    names: tuple[str, ...] = ()
    for joint in links:
        names += tuple(f"link.{joint}.{n}" for n in INERTIAL_NAMES)
    if payload:
        names += tuple(f"payload.{n}" for n in INERTIAL_NAMES)
    count = len(links) + (1 if payload else 0)
    bodies = tuple(slice(10 * i, 10 * i + 10) for i in range(count))
    p = 10 * count
    for term in DRIVE_TERMS:
        names += tuple(f"{term}.{joint}" for joint in dof_names)
    return ParameterLayout(bodies, tuple(links) + ((dof_names[-1],) if payload else ()),
                           bodies[-1] if payload else slice(p, p), slice(p, p + nv), slice(p + nv, p + 2 * nv),
                           slice(p + 2 * nv, p + 3 * nv), names)


class Regressor:
    """τ = τ_known + Y θ (module docstring) on a robot's model.

    Args:
        model: The robot (its description: every body not identified is taken as stated).
        friction_smoothing: ε of the Coulomb columns [rad/s or m/s]; 0: sign(q̇).
        payload: Whether the last body's parameters are unknowns (default: where the robot is a serial chain).
        links: Whether every other body's parameters are unknowns too (the description's links are then only
            the prior: the base parameters of the whole robot).
    """

    def __init__(self, model: RobotModel, friction_smoothing: float = FRICTION_SMOOTHING,
                 payload: bool | None = None, links: bool = False):
        self.robot = model
        self.payload = model.is_serial_chain if payload is None else bool(payload)
        self.friction_smoothing = float(friction_smoothing)
        pm = model.model
        self.body = model._last_body
        moving = [j for j in range(1, pm.njoints) if pm.joints[j].nv > 0]
        self.links = tuple(j for j in moving if j != self.body or not self.payload) if links else ()
        self.identified = self.links + ((self.body,) if self.payload else ())
        self.layout = layout_of(model.dof_names, self.payload, tuple(pm.names[j] for j in self.links))
        if self.payload and pm.names[self.body] != model.dof_names[-1]:
            # the layout names the payload by the last velocity's joint: the last moving body's joint
            self.layout = self.layout._replace(body_joints=self.layout.body_joints[:-1] + (pm.names[self.body],))
        known = pm.copy()
        known.armature[:] = 0.0
        for j in self.identified:
            known.inertias[j] = pin.Inertia.Zero()
        self._known = known
        self._known_data = known.createData()
        self._model = pm.copy()
        self._data = self._model.createData()
        self._columns = np.concatenate([np.arange(10 * (j - 1), 10 * j) for j in self.identified]).astype(int) \
            if self.identified else np.zeros(0, dtype=int)

    @property
    def nv(self) -> int:
        """Degrees of freedom."""
        return self.robot.nv

    def coulomb(self, v: np.ndarray) -> np.ndarray:
        """The Coulomb columns' sign(q̇), smoothed over ε."""
        v = np.asarray(v, dtype=float)
        if self.friction_smoothing == 0.0:
            return np.sign(v)
        return np.tanh(v / self.friction_smoothing)

    def payload_columns(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """∂τ/∂π at one state (nv, 10 per body identified): those bodies' columns of
        ``computeJointTorqueRegressor`` (the last body's last)."""
        Y = pin.computeJointTorqueRegressor(self._model, self._data, q, v, a)
        return np.array(Y[:, self._columns])

    def drive_columns(self, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """∂τ/∂(a, b, F) at one state (nv, 3 nv): diag(q̈), diag(q̇), diag(tanh(q̇ / ε))."""
        v, a = np.asarray(v, dtype=float), np.asarray(a, dtype=float)
        return np.hstack([np.diag(a), np.diag(v), np.diag(self.coulomb(v))])

    def matrix(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Y at one state (nv, p)."""
        drive = self.drive_columns(v, a)
        return np.hstack([self.payload_columns(q, v, a), drive]) if self.identified else drive

    def known_torque(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """τ_known at one state (nv,): every body but the last, as described, no armature [N·m or N]."""
        return pin.rnea(self._known, self._known_data, q, v, a).copy()

    def rows(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Y (T, nv, p) and τ_known (T, nv) at each row of q (T, nq), v, a (T, nv)."""
        q, v, a = np.atleast_2d(q), np.atleast_2d(v), np.atleast_2d(a)
        Y = np.empty((len(q), self.nv, self.layout.size))
        known = np.empty((len(q), self.nv))
        for k in range(len(q)):
            Y[k] = self.matrix(q[k], v[k], a[k])
            known[k] = self.known_torque(q[k], v[k], a[k])
        return Y, known

    def parameters(self, model: RobotModel | None = None, damping: np.ndarray | None = None,
                   friction: np.ndarray | None = None) -> np.ndarray:
        """θ of ``model`` (default: this regressor's): its last body's parameters, its armature, and its damping
        and friction (or the ``damping`` and ``friction`` given: a plant whose drives are terms of its own)."""
        pm = (model or self.robot).model
        parts = [pm.inertias[j].toDynamicParameters() for j in self.identified]
        parts += [np.asarray(pm.armature, dtype=float),
                  np.asarray(pm.damping if damping is None else damping, dtype=float),
                  np.asarray(pm.friction if friction is None else friction, dtype=float)]
        return np.concatenate(parts).astype(float)

    def torque(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """τ_known + Y θ at each row (T, nv) [N·m or N]."""
        Y, known = self.rows(q, v, a)
        return known + Y @ np.asarray(theta, dtype=float)


def pseudo_inertia(pi: np.ndarray) -> np.ndarray:
    """The 4 × 4 pseudo-inertia J = [[Σ, h], [hᵀ, m]] of ten parameters (Σ = ½ tr(I) 1 − I, h = m c, I about the
    frame's origin): a body is physically realisable exactly where J is positive semidefinite (Wensing et al.,
    2017), which holds the positive mass and the triangle inequality."""
    m, h = pi[0], np.asarray(pi[1:4])
    rotational = np.array([[pi[4], pi[5], pi[7]], [pi[5], pi[6], pi[8]], [pi[7], pi[8], pi[9]]])
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(rotational) * np.eye(3) - rotational
    J[:3, 3] = J[3, :3] = h
    J[3, 3] = m
    return J


def parameters_of_pseudo_inertia(J: np.ndarray) -> np.ndarray:
    """The ten parameters of a pseudo-inertia (:func:`pseudo_inertia`'s inverse)."""
    sigma = 0.5 * (J[:3, :3] + J[:3, :3].T)
    rotational = np.trace(sigma) * np.eye(3) - sigma
    h = 0.5 * (J[:3, 3] + J[3, :3])
    return np.array([J[3, 3], *h, rotational[0, 0], rotational[0, 1], rotational[1, 1], rotational[0, 2],
                     rotational[1, 2], rotational[2, 2]])
