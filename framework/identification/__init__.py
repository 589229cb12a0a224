"""Identification of what a description leaves out: the payload at the last link and each joint's drive terms.

* regressor.py: τ = τ_known + Y θ on Pinocchio's ``computeJointTorqueRegressor`` (numbers in, numbers out);
* consistency.py: the nearest physically consistent parameters (pseudo-inertia ⪰ 0, drive terms ≥ 0);
* excitation.py: a Fourier-series excitation within the joint limits, chosen for a well-conditioned regressor;
* smoothing.py: zero-phase Savitzky–Golay derivatives of the positions;
* motion.py: a logged motion, from a run, its ``.npz`` or an arm's CSV;
* least_squares.py: the fit (base parameters, weighted least squares, projection, bootstrap spread);
* overlay.py: the identified model as a file the controller's model reads (``[robot] overlay``).
"""

from .consistency import is_consistent, project
from .excitation import Design, FourierExcitation, design, write_reference
from .least_squares import Fit, FitSettings, fit
from .motion import Motion, from_log, read_csv, read_motion, read_npz
from .regressor import ParameterLayout, Regressor, parameters_of_pseudo_inertia, pseudo_inertia

__all__ = [
    "Design",
    "Fit",
    "FitSettings",
    "FourierExcitation",
    "Motion",
    "ParameterLayout",
    "Regressor",
    "design",
    "fit",
    "from_log",
    "is_consistent",
    "parameters_of_pseudo_inertia",
    "project",
    "pseudo_inertia",
    "read_csv",
    "read_motion",
    "read_npz",
    "write_reference",
]
