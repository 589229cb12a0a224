"""The framework's own plant: each scenario's true model plus its uncertainty, RK4 on the kernels.

The plant integrates M(q) q̈ + H(q, q̇) + d(t, q, q̇) = τ with classical
fourth-order Runge-Kutta on the configuration manifold (positions advanced
with ⊕, so continuous joints stay on their circle), τ held over each step
(the controller's zero-order hold). With step h and f(t, q, v) = ABA(q, v,
τ − d(t, q, v)) on the true model:

    a_1 = f(t, q, v),               v_2 = v + h/2 a_1,  q_2 = q ⊕ h/2 v
    a_2 = f(t + h/2, q_2, v_2),     v_3 = v + h/2 a_2,  q_3 = q ⊕ h/2 v_2
    a_3 = f(t + h/2, q_3, v_3),     v_4 = v + h a_3,    q_4 = q ⊕ h v_3
    a_4 = f(t + h, q_4, v_4)
    q ← q ⊕ h/6 (v + 2 (v_2 + v_3) + v_4),   v ← v + h/6 (a_1 + 2 (a_2 + a_3) + a_4)

``substeps`` = control period / h steps per control period. N scenarios step
in lockstep, one ``pin.abaInParallel`` per stage where they share a model
(framework/dynamics.py). Kernels: framework/kernels/rk4.py (the stages between
the ABA calls) and framework/kernels/uncertainty.py (d).

RK4 is stable only while h λ ≲ 2.8 for every decay rate λ of the ODE. A
joint's dissipation (its damping b, and the slope F_c / ε of its smoothed
friction at rest) on a light link can decay faster than that: an Allegro
fingertip's b / M is 10⁶ 1/s, a Z1 wrist's friction slope / M 10⁵ 1/s. Where
h λ_max(D^½ M⁻¹ D^½) > ``STIFF_LIMIT`` at any of a few configurations (D the
joints' dissipation slopes at rest), the plant takes semi-implicit Euler
steps of h instead (one ABA call each, a quarter of RK4's), the dissipation
taken implicitly as MuJoCo's own integrators take joint damping:
(M + h D) a = τ − d − H, v ← v + h a, q ← q ⊕ h v (framework/kernels/rk4.py),
stable however stiff, first order; a note says so.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..config import PlantSection
from ..dynamics import Dynamics
from ..exceptions import ConfigError
from ..joints import joint_layout, write_joints
from ..kernels import rk4 as rk4_kernels
from ..kernels import tick as tick_kernels
from ..kernels.jit import entry_point
from ..layout import GF, PF, SF, State
from ..model import RobotModel
from ..registry import PLANTS
from ..uncertainty import Uncertainty
from .backend import PlantBackend

#: Plant steps per control period, at most (10 µs steps at 1 kHz; more is a typo, and a run that never ticks).
MAX_SUBSTEPS = 10_000
#: h λ above which the plant integrates the dissipation implicitly (module docstring; RK4's own limit is 2.79).
STIFF_LIMIT = 1.0
#: Configurations at which the stiffness is checked: the neutral one and this many drawn within the limits.
STIFFNESS_SAMPLES = 16


def substeps_per_tick(control_period: float, plant_step: float) -> int:
    """How many plant steps make one control period; an error unless a whole number."""
    if not (control_period > 0 and plant_step > 0):
        raise ConfigError(f"control_period ({control_period}) and plant_step ({plant_step}) must be positive",
                          key="simulation")
    ratio = control_period / plant_step
    count = round(ratio)
    if count < 1 or abs(ratio - count) > 1e-9 * ratio:
        raise ConfigError(f"control_period = {control_period} s is not a whole multiple of "
                          f"plant_step = {plant_step} s (ratio {ratio:.9g})", key="simulation.control_period")
    if count > MAX_SUBSTEPS:
        raise ConfigError(f"plant_step = {plant_step:g} s makes {count:.4g} plant steps per control period "
                          f"(at most {MAX_SUBSTEPS}): a longer plant_step or a shorter control_period",
                          key="simulation.plant_step")
    return count


def stiffnesses(models: Sequence[RobotModel], state: State, plant_step: float) -> list[tuple[float, int]]:
    """Per scenario n of ``state`` (on ``models[n]``): h λ_max(D^½ M(q)⁻¹ D^½), the largest over the neutral
    configuration and ``STIFFNESS_SAMPLES`` drawn within the limits (seeded), D the slopes of scenario n's
    dissipation at rest (its uncertainty terms, written in ``state``); and the joint of the largest (M⁻¹)_jj D_j
    there. M⁻¹ at those configurations is computed once per model (the scenarios of a batch mostly share it)."""
    inverses: dict[int, np.ndarray] = {}
    results = []
    for n, model in enumerate(models):
        slopes = _slopes(model, state, n)
        if not np.any(slopes > 0):
            results.append((0.0, 0))
            continue
        if id(model) not in inverses:
            rng = np.random.default_rng(0)
            samples = [model.neutral()] + [model.random_configuration(rng) for _ in range(STIFFNESS_SAMPLES)]
            inverses[id(model)] = np.array([model.mass_matrix_inverse(q) for q in samples])
        inverse = inverses[id(model)]
        root = np.sqrt(slopes)
        largest = np.linalg.eigvalsh(root[:, None] * inverse * root[None, :]).max(axis=-1)
        worst = int(np.argmax(largest))  # the first of the largest
        if not largest[worst] > 0.0:
            results.append((0.0, 0))
            continue
        results.append((plant_step * float(largest[worst]), int(np.argmax(np.diag(inverse[worst]) * slopes))))
    return results


def _slopes(model: RobotModel, state: State, n: int) -> np.ndarray:
    """The slopes of scenario n's dissipation at rest, per joint."""
    from ..kernels.uncertainty import dissipation_slope

    saved = state.T[SF.VS, n].copy()
    state.T[SF.VS, n] = 0.0
    S, G, P, K = state.arrays
    slopes = np.array([dissipation_slope(S, G, P, K, n, j) for j in range(model.nv)])
    state.T[SF.VS, n] = saved
    return slopes


@PLANTS.register("pinocchio", "the framework's RK4 on Pinocchio", default=True)
class RigidBodyPlant(PlantBackend):
    """N simulated robots: true models and uncertainty terms, ``substeps`` RK4 steps per control period.

    Args:
        models: Each scenario's true model (one joint layout).
        uncertainties: Each scenario's forces unknown to the controller.
        control_period: The length of one :meth:`step` [s].
        plant_step: The RK4 step h [s]; must divide ``control_period``.
        threads: OpenMP threads of the parallel ABA calls.
        state: A packed state to share (the closed loop's own, framework/simulation.py), or None for one of
            its own.
        integrator: ``RK4``, ``implicitfast`` (semi-implicit Euler, the dissipation implicit), or None: RK4
            unless the dissipation is stiff for the step (module docstring).
    """

    #: Time since reset [s]: a plain attribute (the fused tick reads it every tick).
    time: float = 0.0

    def __init__(self, models: Sequence[RobotModel], uncertainties: Sequence[Uncertainty], *,
                 control_period: float, plant_step: float, threads: int = 1, state: State | None = None,
                 integrator: str | None = None):
        first = models[0]
        self.models, self.size = list(models), len(models)
        self.joint_names = first.dof_names
        self.control_period, self.plant_step = float(control_period), float(plant_step)
        self.substeps = substeps_per_tick(control_period, plant_step)
        self.notes: list[str] = []
        joint_layout(first)  # refuses joints the kernels cannot integrate
        self.shared = state is not None
        self.state = state if state is not None else State(self.size, first.nq, first.nv)
        for n, (model, uncertainty) in enumerate(zip(models, uncertainties, strict=True)):
            if not self.shared:
                write_joints(self.state.params, n, model)
                self.state.params.P[PF.CONTROL_PERIOD, n] = control_period
            self.state.params.P[PF.PLANT_STEP, n] = plant_step
            uncertainty.write(self.state.params, n)
        S, G, P, K = self.state.arrays
        C, T = self.state.C, self.state.T
        stiffness = stiffnesses(models, self.state, plant_step)
        n_stiff = int(np.argmax([x[0] for x in stiffness]))
        worst, joint = stiffness[n_stiff]
        if integrator not in (None, "RK4", "implicitfast"):
            raise ConfigError(f'the framework\'s plant integrates with RK4 or implicitfast, not "{integrator}"',
                              key="plant.integrator")
        self.implicit = integrator == "implicitfast" or (integrator is None and worst > STIFF_LIMIT)
        if integrator == "RK4" and worst > STIFF_LIMIT:
            self.notes.append(f"RK4 as asked, though at plant_step = {plant_step:g} s the joints' dissipation on "
                              f"joint '{first.dof_names[joint]}' decays at h λ = {worst:.3g} (RK4 needs ≲ 2.8)")
        if self.implicit and integrator is None:
            self.notes.append(
                f"the framework's plant integrates the joints' damping and friction implicitly: at plant_step = "
                f"{plant_step:g} s their decay rate on joint '{first.dof_names[joint]}' is {worst / plant_step:.3g} "
                f"1/s (h λ = {worst:.3g}, where RK4 needs ≲ 2.8): semi-implicit Euler steps, first order "
                f"(a plant_step of "
                f"{STIFF_LIMIT * plant_step / worst:.2g} s or less keeps RK4)")
        if self.implicit:
            # Each scenario on a model of its own, whose armature each step sets (kernels/rk4.py: implicit_begin).
            self._own = [RobotModel(m.model.copy(), m.source) for m in models]
            self._armature = [np.array(m.model.armature) for m in self._own]  # the model's own, kept
            self._views = [m.model.armature for m in self._own]  # views of Pinocchio's vectors, written in place
            self.aba = Dynamics(self._own, threads, pooled=False).forward(C[SF.QS], T[SF.VS], T[SF.TE])
            self._implicit_begin = entry_point(rk4_kernels.implicit_begin, S, G, P, K, 0.0, 1.0)
            self._implicit_end = entry_point(rk4_kernels.implicit_end, S, G, P, K, np.zeros(self.size * first.nv), 1.0)
        else:
            self.aba = Dynamics(self.models, threads).forward(C[SF.QS], T[SF.VS], T[SF.TE])
        a = self.aba()
        self._begin = entry_point(rk4_kernels.rk4_begin, S, G, P, K, 0.0)
        F, I = self.state.packed  # the stages' entry points take the packed buffers (kernels/tick.py)
        self.stage = entry_point(tick_kernels.stage, F, I, a, 0, 0.0)
        self._last_of_step = entry_point(tick_kernels.last_stage, F, I, a, 0.0)
        self._combine = entry_point(rk4_kernels.rk4_combine, S, G, P, K, a)
        self._packed = (F, I)
        self._steps, self._last_step = range(self.substeps), self.substeps - 1
        self.time = 0.0

    @classmethod
    def from_blocks(cls, blocks: Sequence[Any], section: PlantSection, *, control_period: float,
                    plant_step: float, threads: int = 1, state: State | None = None) -> RigidBodyPlant:
        """The plant of each scenario's blocks (framework/blocks.py): its true model and uncertainty."""
        return cls([b.plant_model for b in blocks], [b.uncertainty for b in blocks], control_period=control_period,
                   plant_step=plant_step, threads=threads, state=state, integrator=section.integrator)

    # -- the backend interface ------------------------------------------------------------

    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        self.state.clear("rk4")
        self.state.C[SF.Q], self.state.T[SF.V] = positions, velocities
        self.time = 0.0

    def step(self, torques: np.ndarray) -> int:
        self.state.T[SF.TAU] = torques  # (a copy onto itself where the loop shares the state)
        if self.implicit:
            return self._implicit_steps()
        self._begin(*self.state.arrays, self.time)
        return self.period()

    def period(self, first_stage: Callable[[np.ndarray, float], None] | None = None,
               last_combination: Callable[[np.ndarray], int] | None = None) -> int:
        """The RK4 steps of one control period, its first begun (the stage-1 state and τ − d at the period's
        start: ``rk4_begin``), each step's four stages as the module docstring writes them; returns the number
        of scenarios whose state left the bound at its end (checked after the last step only).

        The closed loop's fused tick (framework/simulation.py) hands in what it runs beside the last step:
        ``first_stage(a, t)``, the last step's first stage from the acceleration a at its time t (with the
        observer's internal steps, which read only y_k, x̂ and τ_k), and ``last_combination(a)``, the last
        combination (with the next sample taken in). Unset: the plant's own ``rk4_stage`` and ``rk4_combine``."""
        F, I = self._packed
        aba, stage, h = self.aba, self.stage, self.plant_step
        t = self.time
        last = self._last_step
        for step in self._steps:  # stages at t, t + h/2, t + h/2, t + h
            t_half = t + 0.5 * h
            t = t + h
            if step == last and first_stage is not None:
                first_stage(aba(), t_half)
            else:
                stage(F, I, aba(), 0, t_half)
            stage(F, I, aba(), 1, t_half)
            stage(F, I, aba(), 2, t)
            if step < last:
                self._last_of_step(F, I, aba(), t)  # combine, and begin the next step
        self.time = t
        if last_combination is not None:
            return last_combination(aba())
        return int(self._combine(*self.state.arrays, aba()))

    def _implicit_steps(self) -> int:
        """One control period of semi-implicit steps (module docstring); the number of scenarios that left the
        bound in its last step."""
        S, G, P, K = self.state.arrays
        stiff = self.state.T[SF.STIFF_ARMATURE]
        h = self.plant_step
        t = self.time
        unbounded = 0
        for _ in range(self.substeps):
            self._implicit_begin(S, G, P, K, t, h)
            for n, view in enumerate(self._views):
                np.add(self._armature[n], stiff[n], out=view)
            unbounded = int(self._implicit_end(S, G, P, K, self.aba(), h))
            t = t + h
        self.time = t
        return unbounded

    def positions(self) -> np.ndarray:
        return self.state.C[SF.Q]

    def velocities(self) -> np.ndarray:
        return self.state.T[SF.V]

    def stop(self, n: int) -> None:
        self.state.I[GF.STOPPED, n] = 1
