"""The joint layout the kernels integrate on: which configuration columns each degree of freedom owns.

Revolute and prismatic joints are vector spaces (⊕ is +, one column);
continuous joints are SO(2) (cos θ, sin θ: two columns). Every block that
keeps its own packed state writes this layout into it (``write_joints``).
"""

from __future__ import annotations

import pinocchio as pin

from .exceptions import BatchError
from .layout import KF, PF, Rows
from .model import RobotModel

#: Joints the kernels integrate: vector spaces (⊕ is +) and continuous joints (SO(2)).
VECTOR_JOINTS = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
                 "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
CONTINUOUS_JOINTS = ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned")


def joint_layout(model: RobotModel) -> list[tuple[int, int, bool]]:
    """(idx_q, idx_v, continuous) per joint; a BatchError naming the joints the kernels cannot integrate."""
    pin_model = model.model
    joints = [pin_model.joints[j] for j in range(1, pin_model.njoints)]
    other = [f"{pin_model.names[j + 1]} ({joint.shortname()})" for j, joint in enumerate(joints)
             if joint.shortname() not in VECTOR_JOINTS + CONTINUOUS_JOINTS]
    if other:
        raise BatchError(f"joints {other} cannot be simulated (revolute, prismatic and continuous joints can)")
    return [(joint.idx_q, joint.idx_v, joint.shortname() in CONTINUOUS_JOINTS) for joint in joints]


def write_joints(params: Rows, n: int, model: RobotModel) -> None:
    """The joint layout (each degree of freedom's configuration column, continuous or not) and the neutral
    configuration of ``model`` into scenario row n of the parameters."""
    for idx_q, idx_v, continuous in joint_layout(model):
        params.J[KF.IQ, n, idx_v], params.J[KF.CIRCLE, n, idx_v] = idx_q, continuous
    params.C[PF.NEUTRAL, n] = pin.neutral(model.model)
