"""The payload's and the drives' parameters from a logged motion: weighted least squares, physically consistent.

From a :class:`~framework.identification.motion.Motion` (positions and commanded torques only):

1. a log faster than ``MAX_RATE`` averaged over blocks of samples down to it (the same average of positions and
   torques: a linear filter on both sides of the equation, which the smoothing's long window then follows);
   the positions' value, velocity and acceleration by a Savitzky–Golay fit (smoothing.py, zero phase), and the
   torque through the same fit (the same filter on both sides of τ = τ_known + Y θ keeps the equation, whatever
   the fit takes off at high frequency), the torque of row k taken at the middle of its hold, (τ_{k−1} + τ_k) / 2;
2. the rows every 1 / ``rate`` seconds stacked: W θ = τ − τ_known (regressor.py);
3. the base parameters: the combinations of θ that any motion of this robot can tell apart (the row space of
   the regressor at random states: a robot's structure leaves some of the payload's ten parameters out of its
   torques, a planar arm most of them); the others keep the description's values. Columns are scaled to unit
   RMS first, so the condition number compares motions, not units;
4. a joint's equation left out wherever the joint is at or near rest (its speed below ``STICK_FRACTION`` of its
   peak, or 2 ε, anywhere within the window): there dry friction holds the joint with whatever torque it takes
   (stiction), which no Coulomb term states, and the fit's derivatives blur the stop;
5. least squares on the base, then weighted by each joint's residual (a shoulder's torques do not drown a
   wrist's), and projected onto the physically consistent set in the fit's own metric (consistency.py);
6. each estimate's spread: the standard deviation over ``bootstrap`` resamples of blocks of ``block`` seconds
   (blocks, because the smoothed residuals are correlated over the window), each resample fitted and projected
   as the estimate was.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InputError, StillJoints
from ..model import RobotModel
from .consistency import is_consistent, project
from .motion import MIN_SAMPLES, Motion
from .regressor import FRICTION_SMOOTHING, Regressor
from .smoothing import ORDER, half_width_of, smooth

#: A log faster than this is averaged down to it before smoothing [Hz].
MAX_RATE = 1000.0
#: A singular value below this share of the largest spans a combination no motion identifies.
RANK_TOLERANCE = 1e-9
#: The weight of the description's values along what the data cannot tell apart, relative to the data's mean
#: information per base direction (small: it only anchors those directions).
PRIOR_WEIGHT = 1e-10
#: A parameter whose share of the base (its row's squared norm in the base's orthonormal basis, ``Fit.identifiable``)
#: exceeds this is set by the data alone; below it, only in combinations with others.
IDENTIFIED_ALONE = 0.999
#: A joint's equation is left out where its speed is below this share of its peak (module docstring).
STICK_FRACTION = 0.05


@dataclass(frozen=True)
class FitSettings:
    """How a motion is fitted (module docstring).

    Attributes:
        window: The Savitzky–Golay window [s].
        order: Its polynomial degree.
        rate: Rows of the regression per second [Hz] (at most the log's).
        bootstrap: Resamples for the spread (0: none).
        block: The bootstrap's block length [s].
        seed: Seeds the resampling.
        friction_smoothing: ε of the Coulomb columns [rad/s or m/s].
        trim: Seconds left out at the start (a controller's start-up transient).
        links: Identify every link's ten parameters too, not only the payload's (the robot's base parameters).
    """

    window: float = 0.2
    order: int = ORDER
    rate: float = 250.0
    bootstrap: int = 100
    block: float = 1.0
    seed: int = 0
    friction_smoothing: float = FRICTION_SMOOTHING
    trim: float = 0.0
    links: bool = False


@dataclass
class Fit:
    """What the fit gives.

    Attributes:
        regressor: The regressor it was fitted on (its layout names each parameter).
        theta: The estimate, physically consistent.
        unconstrained: The least-squares estimate before the projection.
        prior: The description's values.
        spread: Each parameter's bootstrap standard deviation (NaN without resamples).
        identifiable: Each parameter's share in the base (1: the data alone set it; 0: the description's value).
        rank: Number of base parameters.
        condition_number: Of the column-scaled regressor on the base.
        residual_rms: Per joint, RMS of the torque the fit leaves unexplained [N·m or N].
        torque_rms: Per joint, RMS of the (smoothed) torque [N·m or N].
        rows: Samples in the regression.
        kept: Per joint, the share of them where its equation was kept (it was moving).
        samples: The bootstrap's consistent estimates (resamples, p).
    """

    regressor: Regressor
    theta: np.ndarray
    unconstrained: np.ndarray
    prior: np.ndarray
    spread: np.ndarray
    identifiable: np.ndarray
    rank: int
    condition_number: float
    residual_rms: np.ndarray
    torque_rms: np.ndarray
    rows: int
    kept: np.ndarray
    samples: np.ndarray = field(repr=False)

    @property
    def projected(self) -> bool:
        """Whether the least-squares estimate was inconsistent (the projection moved it)."""
        return not is_consistent(self.unconstrained, self.regressor.layout)


def structural_basis(regressor: Regressor, scale: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """An orthonormal basis (p, r) of the base in the coordinates φ = scale ⊙ θ: the row space of Y at random
    states (positions within the limits, velocities and accelerations of unit size)."""
    model = regressor.robot
    p = regressor.layout.size
    states = max(12, 3 * (p // max(model.nv, 1)) + 12)
    rows = [regressor.matrix(model.random_configuration(rng), rng.normal(size=model.nv), rng.normal(size=model.nv))
            for _ in range(states)]
    Y = np.vstack(rows)
    norms = np.sqrt(np.mean(Y**2, axis=0))
    structural = np.where(norms > 0, norms, 1.0)
    _, sigma, vt = np.linalg.svd(Y / structural, full_matrices=False)
    kept = sigma > RANK_TOLERANCE * sigma[0] if sigma.size and sigma[0] > 0 else np.zeros(0, dtype=bool)
    rows_space = structural[:, None] * vt[kept].T  # the row space of Y, in θ coordinates
    basis, _ = np.linalg.qr(rows_space / scale[:, None])
    return basis


def _gram(A: np.ndarray) -> np.ndarray:
    """Aᵀ A of a tall matrix, summed in one pass (einsum: not the threaded BLAS, whose threads contend with the
    simulation's on a small machine and take a hundred times longer when they do)."""
    return np.einsum("ki,kj->ij", A, A)


def running_minimum(x: np.ndarray, half: int) -> np.ndarray:
    """min of x over the rows i − half … i + half (clipped at the ends), per column: by doubling windows."""
    padded = np.pad(x, ((half, half), (0, 0)), mode="edge")
    width = 2 * half + 1
    lowest, span = padded, 1
    while 2 * span <= width:
        lowest = np.minimum(lowest[:-span], lowest[span:])
        span *= 2
    # two windows of ``span`` rows, overlapping, cover each window of ``width`` rows
    return np.minimum(lowest[:len(x)], lowest[width - span:width - span + len(x)])


def _filtered(motion: Motion, settings: FitSettings
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Positions, velocities, accelerations and torques, smoothed, at the regression's rows, and which joints'
    equations are kept there (rows, nv): those moving throughout the window (module docstring)."""
    held = motion.torque.copy()
    held[1:] = 0.5 * (motion.torque[1:] + motion.torque[:-1])  # the hold's middle: the fit's centre sees both
    times, positions = motion.time, motion.position
    group = max(1, int(round(1.0 / (MAX_RATE * motion.step))))
    if group > 1:
        count = len(times) // group
        times, positions, held = (x[:count * group].reshape(count, group, *x.shape[1:]).mean(axis=1)
                                  for x in (times, positions, held))
    if len(times) < MIN_SAMPLES:
        raise InputError(f"{motion.source}: {len(times)} samples at {MAX_RATE:g} Hz: record longer")
    step = float(times[1] - times[0])
    half = half_width_of(settings.window, step, settings.order)
    position, velocity, acceleration = smooth(positions, step, half, settings.order, (0, 1, 2))
    (torque,) = smooth(held, step, half, settings.order, (0,))
    time = times[half:len(times) - half]
    speed = np.abs(velocity)
    threshold = np.maximum(STICK_FRACTION * np.max(speed, axis=0), 2.0 * settings.friction_smoothing)
    moving = running_minimum(speed, half) >= threshold
    stride = max(1, int(round(1.0 / (settings.rate * step))))
    keep = np.arange(0, len(time), stride)
    keep = keep[time[keep] >= times[0] + settings.trim]
    if len(keep) < 2:
        raise InputError(f"{motion.source}: {len(keep)} samples left after the smoothing window and the trim: "
                         "record longer")
    return position[keep], velocity[keep], acceleration[keep], torque[keep], moving[keep]


def fit(model: RobotModel, motion: Motion, settings: FitSettings | None = None,
        payload: bool | None = None) -> Fit:
    """Identify the payload and the drive terms of ``model`` (its description) from ``motion``."""
    settings = settings or FitSettings()
    if motion.position.shape[1] != model.nv:
        raise InputError(f"{motion.source}: {motion.position.shape[1]} joints, the robot has {model.nv}")
    regressor = Regressor(model, settings.friction_smoothing, payload, settings.links)
    theta_pos, v, a, tau, moving = _filtered(motion, settings)
    return solve(regressor, model.configurations(theta_pos), v, a, tau, moving, settings, motion.source)


def solve(regressor: Regressor, q: np.ndarray, v: np.ndarray, a: np.ndarray, tau: np.ndarray,
          moving: np.ndarray | None = None, settings: FitSettings | None = None, source: str = "the motion") -> Fit:
    """Steps 3 to 6 of the module docstring on states q (T, nq), v, a (T, nv) and torques τ (T, nv) already
    smoothed (or exact), rows every 1 / ``settings.rate`` seconds; ``moving`` (T, nv): which joints' equations to
    keep (default: all)."""
    settings = settings or FitSettings()
    model = regressor.robot
    layout = regressor.layout
    moving = np.ones(np.shape(v), dtype=bool) if moving is None else np.asarray(moving, dtype=bool)
    Y, known = regressor.rows(q, v, a)
    T, nv, p = Y.shape
    kept = moving.reshape(T * nv)
    if not np.all(np.any(moving, axis=0)):
        still = [model.dof_names[j] for j in np.flatnonzero(~np.any(moving, axis=0))]
        raise StillJoints(f"{source}: joint(s) {still} never move throughout a smoothing window: nothing to "
                          "identify their drives from", tuple(still))
    W = Y.reshape(T * nv, p)[kept]
    joint_of = np.tile(np.arange(nv), T)[kept]
    sample_of = np.repeat(np.arange(T), nv)[kept]
    prior = regressor.parameters()
    y = (tau - known).reshape(T * nv)[kept]
    norms = np.sqrt(np.mean(W**2, axis=0))
    scale = np.where(norms > 0, norms, 1.0)  # φ = scale ⊙ θ: columns of unit RMS
    basis = structural_basis(regressor, scale, np.random.default_rng(settings.seed))
    rank = basis.shape[1]
    if rank == 0:
        raise InputError(f"{source}: the motion leaves every parameter out of the torques")
    A = (W / scale) @ basis  # the base regressor
    b = y - W @ prior  # what the description does not explain
    gram = _gram(A)
    eig = np.linalg.eigvalsh(gram)
    condition = float(np.sqrt(eig[-1] / eig[0])) if eig[0] > 0 else float("inf")
    if not np.isfinite(condition) or condition > 1e12:
        raise InputError(f"{source}: the motion does not excite the base parameters (condition number "
                         f"{condition:.3g}): log a richer motion (identify's excitation)")
    beta = np.linalg.solve(gram, A.T @ b)
    residual = b - A @ beta
    spread_per_joint = np.sqrt(np.bincount(joint_of, residual**2, nv) / np.bincount(joint_of, minlength=nv))
    floor = 1e-9 * max(float(np.max(spread_per_joint)), 1e-300)
    weight = 1.0 / np.maximum(spread_per_joint, floor)[joint_of]
    Aw, bw = A * weight[:, None], b * weight
    information = _gram(Aw)
    beta = np.linalg.solve(information, Aw.T @ bw)

    def estimate(information: np.ndarray, base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The unconstrained and the consistent θ for the base estimate ``base`` and its information matrix."""
        unconstrained = prior + (basis @ base) / scale
        anchor = PRIOR_WEIGHT * np.trace(information) / rank
        metric_phi = basis @ information @ basis.T + anchor * (np.eye(p) - basis @ basis.T)
        metric = metric_phi * np.outer(scale, scale)
        return unconstrained, project(unconstrained, metric, layout)

    unconstrained, theta = estimate(information, beta)
    rng = np.random.default_rng(settings.seed)
    per_block = max(1, int(round(settings.block * settings.rate)))
    starts = np.searchsorted(sample_of, np.arange(0, T, per_block))
    blocks = [slice(int(lo), int(hi)) for lo, hi in zip(starts, [*starts[1:], len(sample_of)]) if hi > lo]
    samples = np.empty((settings.bootstrap, p))
    if settings.bootstrap > 0 and len(blocks) >= 2:
        F = np.array([Aw[s].T @ Aw[s] for s in blocks])
        g = np.array([Aw[s].T @ bw[s] for s in blocks])
        for i in range(settings.bootstrap):
            counts = rng.multinomial(len(blocks), np.full(len(blocks), 1.0 / len(blocks)))
            Fi, gi = np.tensordot(counts, F, 1), counts @ g
            samples[i] = estimate(Fi, np.linalg.lstsq(Fi, gi, rcond=None)[0])[1]
        spread = np.std(samples, axis=0, ddof=1)
    else:
        samples, spread = samples[:0], np.full(p, np.nan)
    unexplained = np.where(moving, tau - (known + Y @ theta), 0.0)
    residual_rms = np.sqrt(np.sum(unexplained**2, axis=0) / np.sum(moving, axis=0))
    identifiable = np.sum(basis**2, axis=1)
    return Fit(regressor, theta, unconstrained, prior, spread, identifiable, rank, condition, residual_rms,
               np.sqrt(np.mean(tau**2, axis=0)), T, np.mean(moving, axis=0), samples)
