"""PD control with gravity compensation (Takegaki and Arimoto, 1981): the law industrial arms run.

    τ = K_P (q_d ⊖ q) + K_D (q̇_d − q̇̂) + g(q) + c + k (q − q_s)

in torque units per joint, g(q) = RNEA(q, 0, 0) the model's gravity torque,
c the compensation of the joint damping and friction the description
states (framework/controllers/dissipation.py, as for CTC) and k (q − q_s)
its joint springs at the measured position, as CTC adds them. With q̇_d = 0 it
is globally asymptotically stable for any positive gains (the Lyapunov
function ½ q̇ᵀ M q̇ + ½ eᵀ K_P e); along a moving reference it leaves the
inertial and Coriolis torques to the feedback, which is what CTC adds over it.

Default gains: per joint K_P = M_j ω², K_D = 2 M_j ω, ω = √(K_e) of the
config's ``[controller] kp`` (15 rad/s by default), M_j the joint's least
effective inertia along the reference, 1 / (M⁻¹)_jj: CTC's stiffness and
damping on the joint's lightest posture, decoupled.
Kernel: ``front`` and ``torque`` in framework/kernels/controllers.py (the PD flag).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..config import PerJoint, positive
from ..exceptions import ConfigError
from ..layout import KF, PF, Rows
from ..registry import CONTROLLERS
from .computed_torque import ComputedTorqueController
from .controller import Controller


@dataclass(frozen=True)
class PdGravitySection:
    """PD + gravity gains in torque units; unset: CTC's on each joint's least inertia."""

    kp: PerJoint | None = field(default=None, metadata=positive())  # K_P [N·m/rad]; unset: M_j ω²
    kd: PerJoint | None = field(default=None, metadata=positive())  # K_D [N·m·s/rad]; unset: 2 M_j ω


@CONTROLLERS.register("pd-gravity", "PD with gravity compensation (Takegaki-Arimoto): the industrial law",
                      section=PdGravitySection, key="pd_gravity")
class PdGravityController(Controller):
    """PD control plus the model's gravity torque (module docstring).

    Args:
        computed_torque: The CTC part whose model, dissipation compensation and kernel fields it shares; its
            gains are replaced by the torque-unit ones.
        kp: K_P per joint [N·m/rad or N/m].
        kd: K_D per joint [N·m·s/rad or N·s/m].
    """

    rnea_velocity = "REST"

    def __init__(self, computed_torque: ComputedTorqueController, kp: ArrayLike, kd: ArrayLike):
        nv = computed_torque.model.nv
        self.computed_torque = computed_torque
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (nv,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), (nv,)).copy()
        if not (np.all(np.isfinite(self.kp) & (self.kp > 0)) and np.all(np.isfinite(self.kd) & (self.kd > 0))):
            raise ConfigError(f"PD + gravity gains must be finite and > 0, got kp = {self.kp.tolist()}, "
                              f"kd = {self.kd.tolist()}")
        self.model = computed_torque.model

    @classmethod
    def from_config(cls, scenario: Any) -> PdGravityController:
        """The gains of ``[controller.pd_gravity]``, or CTC's on each joint's least inertia (module docstring)."""
        computed_torque = ComputedTorqueController.from_config(scenario)
        section = scenario.config.controller.pd_gravity
        inertia, omega = scenario.envelope.inertia, np.sqrt(computed_torque.kp)
        kp = inertia * omega ** 2 if section.kp is None else scenario.per_joint(section.kp, "controller.pd_gravity.kp")
        kd = 2 * inertia * omega if section.kd is None else scenario.per_joint(section.kd, "controller.pd_gravity.kd")
        return cls(computed_torque, kp, kd)

    def write(self, params: Rows, n: int, control_period: float) -> None:
        self.computed_torque.write(params, n, control_period)  # the dissipation compensation
        params.T[PF.KP, n], params.T[PF.KD, n] = self.kp, self.kd  # in torque units, with the PD flag
        params.I[KF.PD, n] = 1
