"""The closed loop's arithmetic, written once, as numba kernels over a leading scenario axis (N ≥ 1).

One module per block kind; each kernel works on the packed state of
framework/layout.py. A single run is N = 1, a batch N > 1: the same code.

* ``lie``: ⊕ and ⊖ per degree of freedom (vector-space and continuous joints);
* ``uncertainty``: the plant's unmodelled forces;
* ``plant``: the RK4 stages;
* ``observers``: the sliding-mode steps (TOSM, SOSM, Levant; three discretisations), finite difference,
  true velocity;
* ``onn``: the Chebyshev nodes, output and learning;
* ``controllers``: errors, reference acceleration, torque assembly, saturation;
* ``sensor``: quantisation, noise, delay, faults;
* ``tick``: the fused entry points one tick calls.
"""
