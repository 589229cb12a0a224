"""The structured adaptation's arithmetic: the payload's and the drives' terms on the regressor, and their update
(framework/controllers/adaptation.py states the law).

Per scenario n, on a serial chain of one-degree-of-freedom joints (revolute or prismatic, their velocity index
j = 0 .. nv − 1 in chain order), Pinocchio's conventions: each joint's placement in its parent's frame
(``PLACE``: the rotation row by row, then the translation), its axis in its own frame (``AXIS``), the body
velocities v and accelerations a (with gravity, a_0 = −g) propagated root to tip as RNEA's forward pass,

    v_j = ᶦX_λ v_λ + S_j q̇_j,   a_j = ᶦX_λ a_λ + S_j q̈_j + v_j × S_j q̇_j,

and the payload body's force f = I(Δπ) a + v ×* I(Δπ) v carried back to each joint, τ_j = S_jᵀ f_j: the
payload's columns of RNEA's regressor times Δπ, which ``adapted_torque`` adds to each joint's drive terms
Δa q̈_cmd + Δb q̇_r + ΔF tanh(q̇_r / ε). The update's payload gradient Y_pᵀ s = Φ(v, a)ᵀ (J s) is the same
force's sensitivity to each of the ten parameters against the body velocity that the joint velocities s
would give, J s, which the forward pass carries beside v.
"""

from __future__ import annotations

import math

import numpy as np

from ..layout import KF, PF, SF
from .jit import kernel

#: The adaptation's fields (framework/layout.py). Parameters: the chain's placements and axes per joint; gravity;
#: the payload body's described parameters π_0 (ten scalars), its gains (dt Γ, ten scalars) and mass bounds; each
#: joint's drive gains (dt Γ for Δa, Δb, ΔF), the bounds of Δa, Δb, ΔF and the inertia the adaptation may add to
#: the joint (ROOM). State: Δπ (ten scalars) and Δa, Δb, ΔF per joint (zero: the description). Scratch: the adapted
#: torque per joint, the reference velocity q̇_r, the payload's gradient (ten scalars), each joint's placement and
#: its column of the last body's Jacobian (in that body's frame). Integers: whether the payload and the drives are
#: adapted, and whether each joint is prismatic.
FLOAT_FIELDS = (("parameter", "PLACE0 PLACE1 PLACE2 PLACE3 PLACE4 PLACE5 PLACE6 PLACE7 PLACE8 PLACE9 PLACE10 "
                              "PLACE11 AXIS0 AXIS1 AXIS2 GRAVITY0 GRAVITY1 GRAVITY2 "
                              "PRIOR0 PRIOR1 PRIOR2 PRIOR3 PRIOR4 PRIOR5 PRIOR6 PRIOR7 PRIOR8 PRIOR9 "
                              "PAYLOAD_GAIN0 PAYLOAD_GAIN1 PAYLOAD_GAIN2 PAYLOAD_GAIN3 PAYLOAD_GAIN4 PAYLOAD_GAIN5 "
                              "PAYLOAD_GAIN6 PAYLOAD_GAIN7 PAYLOAD_GAIN8 PAYLOAD_GAIN9 MASS_LOW MASS_HIGH "
                              "DRIVE_GAIN0 DRIVE_GAIN1 DRIVE_GAIN2 DRIVE_LOW0 DRIVE_LOW1 DRIVE_LOW2 "
                              "DRIVE_HIGH0 DRIVE_HIGH1 DRIVE_HIGH2 ROOM"),
                ("state", "PAYLOAD0 PAYLOAD1 PAYLOAD2 PAYLOAD3 PAYLOAD4 PAYLOAD5 PAYLOAD6 PAYLOAD7 PAYLOAD8 "
                          "PAYLOAD9 DRIVE0 DRIVE1 DRIVE2"),
                ("scratch", "ADAPTED REFERENCE_VELOCITY GRADIENT0 GRADIENT1 GRADIENT2 GRADIENT3 GRADIENT4 "
                            "GRADIENT5 GRADIENT6 GRADIENT7 GRADIENT8 GRADIENT9 LINK0 LINK1 LINK2 LINK3 LINK4 LINK5 "
                            "LINK6 LINK7 LINK8 LINK9 LINK10 LINK11 JAC0 JAC1 JAC2 JAC3 JAC4 JAC5"))
INTEGER_FIELDS = (("parameter", "ADAPT_PAYLOAD ADAPT_DRIVES PRISMATIC"),)


@kernel
def cross(ax, ay, az, bx, by, bz):
    """a × b."""
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@kernel
def inertia_times(pi, vx, vy, vz, wx, wy, wz):
    """I(π) (v, ω) for π = (m, m c, I about the frame's origin in Pinocchio's order): (m v − h × ω, h × v + I ω)."""
    m, hx, hy, hz = pi[0], pi[1], pi[2], pi[3]
    ixx, ixy, iyy, ixz, iyz, izz = pi[4], pi[5], pi[6], pi[7], pi[8], pi[9]
    cx, cy, cz = cross(hx, hy, hz, wx, wy, wz)
    nx, ny, nz = cross(hx, hy, hz, vx, vy, vz)
    return (m * vx - cx, m * vy - cy, m * vz - cz,
            nx + ixx * wx + ixy * wy + ixz * wz, ny + ixy * wx + iyy * wy + iyz * wz,
            nz + ixz * wx + iyz * wy + izz * wz)


@kernel
def body_force(pi, v, a):
    """f = I(π) a + v ×* I(π) v for the body velocity v and acceleration a (6: linear, angular)."""
    px, py, pz, lx, ly, lz = inertia_times(pi, v[0], v[1], v[2], v[3], v[4], v[5])
    fx, fy, fz, nx, ny, nz = inertia_times(pi, a[0], a[1], a[2], a[3], a[4], a[5])
    # (v, ω) ×* (p, l) = (ω × p, ω × l + v × p)
    c1 = cross(v[3], v[4], v[5], px, py, pz)
    c2 = cross(v[3], v[4], v[5], lx, ly, lz)
    c3 = cross(v[0], v[1], v[2], px, py, pz)
    return (fx + c1[0], fy + c1[1], fz + c1[2], nx + c2[0] + c3[0], ny + c2[1] + c3[1], nz + c2[2] + c3[2])


@kernel
def motion_inverse(x, r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz):
    """x ← ᶦX_λ x for the placement (R, p) of frame i in frame λ: (Rᵀ (x_lin + x_ω × p), Rᵀ x_ω), in place."""
    cx, cy, cz = cross(x[3], x[4], x[5], tx, ty, tz)
    lx, ly, lz = x[0] + cx, x[1] + cy, x[2] + cz
    ox, oy, oz = x[3], x[4], x[5]
    x[0] = r00 * lx + r10 * ly + r20 * lz
    x[1] = r01 * lx + r11 * ly + r21 * lz
    x[2] = r02 * lx + r12 * ly + r22 * lz
    x[3] = r00 * ox + r10 * oy + r20 * oz
    x[4] = r01 * ox + r11 * oy + r21 * oz
    x[5] = r02 * ox + r12 * oy + r22 * oz


@kernel
def chain_forward(S, P, K, n, velocity, acceleration, rates, v, a, w, column):
    """The forward pass along the chain (module docstring) at the configuration S[SF.Y, n], joint velocities
    ``velocity``, accelerations ``acceleration`` and rates ``rates`` (rows of nv): each joint's placement in its
    parent's frame into S[LINK0..11, n, j], the last body's Jacobian's column j (in its frame) into S[JAC0..5, n, j],
    and the last body's v, a (gravity included) and J rates into v, a, w (``column``: 6 floats of work)."""
    nv = K.shape[2]
    v[:] = 0.0
    w[:] = 0.0
    a[0], a[1], a[2] = -P[PF.GRAVITY0, n, 0], -P[PF.GRAVITY1, n, 0], -P[PF.GRAVITY2, n, 0]
    a[3] = a[4] = a[5] = 0.0
    for j in range(nv):
        ux, uy, uz = P[PF.AXIS0, n, j], P[PF.AXIS1, n, j], P[PF.AXIS2, n, j]
        i = K[KF.IQ, n, j]
        prismatic = K[KF.PRISMATIC, n, j] != 0
        # the joint's own motion M_J(q): a rotation about u (Rodrigues) or a translation along u
        if prismatic:
            c, s, d = 1.0, 0.0, S[SF.Y, n, i]
        elif K[KF.CIRCLE, n, j] != 0:
            c, s, d = S[SF.Y, n, i], S[SF.Y, n, i + 1], 0.0
        else:
            c, s, d = math.cos(S[SF.Y, n, i]), math.sin(S[SF.Y, n, i]), 0.0
        t = 1.0 - c
        j00, j01, j02 = c + t * ux * ux, t * ux * uy - s * uz, t * ux * uz + s * uy
        j10, j11, j12 = t * ux * uy + s * uz, c + t * uy * uy, t * uy * uz - s * ux
        j20, j21, j22 = t * ux * uz - s * uy, t * uy * uz + s * ux, c + t * uz * uz
        p00, p01, p02 = P[PF.PLACE0, n, j], P[PF.PLACE1, n, j], P[PF.PLACE2, n, j]
        p10, p11, p12 = P[PF.PLACE3, n, j], P[PF.PLACE4, n, j], P[PF.PLACE5, n, j]
        p20, p21, p22 = P[PF.PLACE6, n, j], P[PF.PLACE7, n, j], P[PF.PLACE8, n, j]
        # liMi = placement · M_J: R = R_p R_J, p = p_p + R_p (u d)
        r00 = p00 * j00 + p01 * j10 + p02 * j20
        r01 = p00 * j01 + p01 * j11 + p02 * j21
        r02 = p00 * j02 + p01 * j12 + p02 * j22
        r10 = p10 * j00 + p11 * j10 + p12 * j20
        r11 = p10 * j01 + p11 * j11 + p12 * j21
        r12 = p10 * j02 + p11 * j12 + p12 * j22
        r20 = p20 * j00 + p21 * j10 + p22 * j20
        r21 = p20 * j01 + p21 * j11 + p22 * j21
        r22 = p20 * j02 + p21 * j12 + p22 * j22
        tx = P[PF.PLACE9, n, j] + d * (p00 * ux + p01 * uy + p02 * uz)
        ty = P[PF.PLACE10, n, j] + d * (p10 * ux + p11 * uy + p12 * uz)
        tz = P[PF.PLACE11, n, j] + d * (p20 * ux + p21 * uy + p22 * uz)
        link = (r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz)
        for m in range(12):
            S[SF.LINK0 + m, n, j] = link[m]
        for x in (v, a, w):  # ᶦX_λ x = (Rᵀ (x_lin + x_ω × p), Rᵀ x_ω)
            motion_inverse(x, r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz)
        for i in range(j):  # the earlier joints' Jacobian columns, carried into this joint's frame
            for m in range(6):
                column[m] = S[SF.JAC0 + m, n, i]
            motion_inverse(column, r00, r01, r02, r10, r11, r12, r20, r21, r22, tx, ty, tz)
            for m in range(6):
                S[SF.JAC0 + m, n, i] = column[m]
        for m in range(6):
            S[SF.JAC0 + m, n, j] = 0.0
        S[SF.JAC0 + (0 if K[KF.PRISMATIC, n, j] != 0 else 3), n, j] = ux
        S[SF.JAC1 + (0 if K[KF.PRISMATIC, n, j] != 0 else 3), n, j] = uy
        S[SF.JAC2 + (0 if K[KF.PRISMATIC, n, j] != 0 else 3), n, j] = uz
        qd, qdd, rate = velocity[j], acceleration[j], rates[j]
        base = 0 if prismatic else 3  # S_j = (u, 0) or (0, u)
        v[base] += ux * qd
        v[base + 1] += uy * qd
        v[base + 2] += uz * qd
        w[base] += ux * rate
        w[base + 1] += uy * rate
        w[base + 2] += uz * rate
        # a += S q̈ + v × (S q̇): (0, u q̇) gives (v_lin × u q̇, ω × u q̇); (u q̇, 0) gives (ω × u q̇, 0)
        a[base] += ux * qdd
        a[base + 1] += uy * qdd
        a[base + 2] += uz * qdd
        if prismatic:
            cx, cy, cz = cross(v[3], v[4], v[5], ux * qd, uy * qd, uz * qd)
            a[0] += cx
            a[1] += cy
            a[2] += cz
        else:
            cx, cy, cz = cross(v[0], v[1], v[2], ux * qd, uy * qd, uz * qd)
            a[0] += cx
            a[1] += cy
            a[2] += cz
            cx, cy, cz = cross(v[3], v[4], v[5], ux * qd, uy * qd, uz * qd)
            a[3] += cx
            a[4] += cy
            a[5] += cz


@kernel
def chain_backward(S, P, K, n, f, out):
    """The last body's force f (6, its frame) carried back along the chain: out[j] = S_jᵀ f_j."""
    nv = K.shape[2]
    fx, fy, fz, nx, ny, nz = f[0], f[1], f[2], f[3], f[4], f[5]
    for j in range(nv - 1, -1, -1):
        ux, uy, uz = P[PF.AXIS0, n, j], P[PF.AXIS1, n, j], P[PF.AXIS2, n, j]
        if K[KF.PRISMATIC, n, j] != 0:
            out[j] = ux * fx + uy * fy + uz * fz
        else:
            out[j] = ux * nx + uy * ny + uz * nz
        # into the parent's frame: ˡf = (R f, R n + p × R f)
        r00, r01, r02 = S[SF.LINK0, n, j], S[SF.LINK1, n, j], S[SF.LINK2, n, j]
        r10, r11, r12 = S[SF.LINK3, n, j], S[SF.LINK4, n, j], S[SF.LINK5, n, j]
        r20, r21, r22 = S[SF.LINK6, n, j], S[SF.LINK7, n, j], S[SF.LINK8, n, j]
        tx, ty, tz = S[SF.LINK9, n, j], S[SF.LINK10, n, j], S[SF.LINK11, n, j]
        gx = r00 * fx + r01 * fy + r02 * fz
        gy = r10 * fx + r11 * fy + r12 * fz
        gz = r20 * fx + r21 * fy + r22 * fz
        mx = r00 * nx + r01 * ny + r02 * nz
        my = r10 * nx + r11 * ny + r12 * nz
        mz = r20 * nx + r21 * ny + r22 * nz
        cx, cy, cz = cross(tx, ty, tz, gx, gy, gz)
        fx, fy, fz, nx, ny, nz = gx, gy, gz, mx + cx, my + cy, mz + cz


@kernel
def adapted_torque(S, P, K, n, acceleration):
    """Scenario n's adapted torque Y Δθ̂ into S[ADAPTED, n] at y, x̂2 and the commanded acceleration
    ``acceleration`` (the reference velocity q̇_r already in S[REFERENCE_VELOCITY, n]), and the payload's gradient
    Y_pᵀ s (s = S[SLIDE, n]) into S[GRADIENT0..9, n, 0]."""
    nv = K.shape[2]
    for j in range(nv):
        total = 0.0
        if K[KF.ADAPT_DRIVES, n, 0] != 0:
            vr = S[SF.REFERENCE_VELOCITY, n, j]
            total = (S[SF.DRIVE0, n, j] * acceleration[j] + S[SF.DRIVE1, n, j] * vr
                     + S[SF.DRIVE2, n, j] * math.tanh(vr / P[PF.FRICTION_SMOOTHING, n, j]))
        S[SF.ADAPTED, n, j] = total
    if K[KF.ADAPT_PAYLOAD, n, 0] == 0:
        return
    work = np.empty(40 + nv)  # one allocation: v, a, J s, f, a Jacobian column, π, the joint torques
    v, a, w, f, column, pi, torques = (work[0:6], work[6:12], work[12:18], work[18:24], work[24:30], work[30:40],
                                       work[40:])
    chain_forward(S, P, K, n, S[SF.X2, n], acceleration, S[SF.SLIDE, n], v, a, w, column)
    for k in range(10):
        pi[k] = S[SF.PAYLOAD0 + k, n, 0]
    f[:] = body_force(pi, v, a)
    chain_backward(S, P, K, n, f, torques)
    for j in range(nv):
        S[SF.ADAPTED, n, j] += torques[j]
    for k in range(10):  # ∂(w · f)/∂π_k: the force of the unit parameter k against J s
        pi[:] = 0.0
        pi[k] = 1.0
        f[:] = body_force(pi, v, a)
        S[SF.GRADIENT0 + k, n, 0] = (w[0] * f[0] + w[1] * f[1] + w[2] * f[2] + w[3] * f[3] + w[4] * f[4]
                                     + w[5] * f[5])


@kernel
def adapt(S, P, K, n, acceleration):
    """One update of scenario n's estimates (the tick's torque not saturated): Δθ̂ += dt Γ Yᵀ s, the drive terms
    clipped to their bounds and the payload projected (``project``)."""
    nv = K.shape[2]
    if K[KF.ADAPT_DRIVES, n, 0] != 0:
        for j in range(nv):
            s, vr = S[SF.SLIDE, n, j], S[SF.REFERENCE_VELOCITY, n, j]
            columns = (acceleration[j], vr, math.tanh(vr / P[PF.FRICTION_SMOOTHING, n, j]))
            for c in range(3):
                x = S[SF.DRIVE0 + c, n, j] + P[PF.DRIVE_GAIN0 + c, n, j] * columns[c] * s
                low, high = P[PF.DRIVE_LOW0 + c, n, j], P[PF.DRIVE_HIGH0 + c, n, j]
                S[SF.DRIVE0 + c, n, j] = low if x < low else (high if x > high else x)
    if K[KF.ADAPT_PAYLOAD, n, 0] != 0:
        work = np.empty(42)  # one allocation: π, and the projection's two 4 × 4 matrices
        pi, J, L = work[:10], work[10:26].reshape((4, 4)), work[26:42].reshape((4, 4))
        for k in range(10):
            S[SF.PAYLOAD0 + k, n, 0] += P[PF.PAYLOAD_GAIN0 + k, n, 0] * S[SF.GRADIENT0 + k, n, 0]
            pi[k] = P[PF.PRIOR0 + k, n, 0] + S[SF.PAYLOAD0 + k, n, 0]
        if project(pi, P[PF.MASS_LOW, n, 0], P[PF.MASS_HIGH, n, 0], J, L):
            for k in range(10):
                S[SF.PAYLOAD0 + k, n, 0] = pi[k] - P[PF.PRIOR0 + k, n, 0]
        # the inertia Δπ adds to each joint here, ΔM_jj = J_jᵀ I(Δπ) J_j, within the joint's room beside its
        # armature's: else Δπ is scaled towards the description (a consistent body between two consistent ones)
        for k in range(10):
            pi[k] = S[SF.PAYLOAD0 + k, n, 0]
        scale = 1.0
        for j in range(nv):
            jx, jy, jz = S[SF.JAC0, n, j], S[SF.JAC1, n, j], S[SF.JAC2, n, j]
            ox, oy, oz = S[SF.JAC3, n, j], S[SF.JAC4, n, j], S[SF.JAC5, n, j]
            fx, fy, fz, nx, ny, nz = inertia_times(pi, jx, jy, jz, ox, oy, oz)
            added = jx * fx + jy * fy + jz * fz + ox * nx + oy * ny + oz * nz
            room = P[PF.ROOM, n, j] - (S[SF.DRIVE0, n, j] if K[KF.ADAPT_DRIVES, n, 0] != 0 else 0.0)
            if room < 0.0:
                room = 0.0
            if added * scale > room:
                scale = room / added
        if scale < 1.0:
            for k in range(10):
                S[SF.PAYLOAD0 + k, n, 0] *= scale


@kernel
def pseudo_inertia(pi, J):
    """The 4 × 4 pseudo-inertia [[Σ, h], [hᵀ, m]] of π, Σ = ½ tr(I) 1 − I (I about the frame's origin)."""
    half = 0.5 * (pi[4] + pi[6] + pi[9])
    J[0, 0], J[1, 1], J[2, 2] = half - pi[4], half - pi[6], half - pi[9]
    J[0, 1] = J[1, 0] = -pi[5]
    J[0, 2] = J[2, 0] = -pi[7]
    J[1, 2] = J[2, 1] = -pi[8]
    for r in range(3):
        J[r, 3] = J[3, r] = pi[1 + r]
    J[3, 3] = pi[0]


@kernel
def positive_semidefinite(J, L):
    """Whether the symmetric 4 × 4 J has a Cholesky factorisation with positive pivots (then it is positive
    definite; a matrix on the boundary counts as not, and is projected, which leaves it as it is)."""
    L[:, :] = 0.0  # the Cholesky factor (work)
    for i in range(4):
        for k in range(i + 1):
            total = J[i, k]
            for m in range(k):
                total -= L[i, m] * L[k, m]
            if i == k:
                if total <= 0.0:
                    return False
                L[i, i] = math.sqrt(total)
            else:
                L[i, k] = total / L[k, k]
    return True


@kernel
def nearest_positive_semidefinite(J):
    """J ← its nearest positive semidefinite matrix in the Frobenius norm: cyclic Jacobi rotations to its
    eigenvectors, the negative eigenvalues set to zero."""
    A = J.copy()
    V = np.eye(4)
    for _ in range(50):
        off = 0.0
        for p in range(4):
            for q in range(p + 1, 4):
                off += A[p, q] * A[p, q]
        if off <= 1e-30 * (A[0, 0] ** 2 + A[1, 1] ** 2 + A[2, 2] ** 2 + A[3, 3] ** 2) or off == 0.0:
            break
        for p in range(4):
            for q in range(p + 1, 4):
                if A[p, q] == 0.0:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * A[p, q])
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + math.sqrt(theta * theta + 1.0))
                c = 1.0 / math.sqrt(t * t + 1.0)
                s = t * c
                for k in range(4):  # A ← Gᵀ A G
                    akp, akq = A[k, p], A[k, q]
                    A[k, p], A[k, q] = c * akp - s * akq, s * akp + c * akq
                for k in range(4):
                    apk, aqk = A[p, k], A[q, k]
                    A[p, k], A[q, k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(4):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p], V[k, q] = c * vkp - s * vkq, s * vkp + c * vkq
    for r in range(4):
        for c2 in range(4):
            total = 0.0
            for e in range(4):
                if A[e, e] > 0.0:
                    total += V[r, e] * A[e, e] * V[c2, e]
            J[r, c2] = total


@kernel
def project(pi, low, high, J, L):
    """π made physically consistent (its pseudo-inertia positive semidefinite) with its mass in [low, high], in
    place; whether it changed (J, L: 4 × 4 work)."""
    pseudo_inertia(pi, J)
    if low <= pi[0] <= high and positive_semidefinite(J, L):
        return False
    nearest_positive_semidefinite(J)
    mass = J[3, 3]
    if mass <= 0.0:  # nothing of the body left: a point mass at its joint's frame origin
        J[:, :] = 0.0
        J[3, 3] = mass = low
    scale = min(max(mass, low), high) / mass
    for r in range(4):
        for c in range(4):
            J[r, c] *= scale
    trace = J[0, 0] + J[1, 1] + J[2, 2]  # I = tr(Σ) 1 − Σ
    pi[0] = J[3, 3]
    pi[1], pi[2], pi[3] = J[0, 3], J[1, 3], J[2, 3]
    pi[4], pi[6], pi[9] = trace - J[0, 0], trace - J[1, 1], trace - J[2, 2]
    pi[5], pi[7], pi[8] = -J[0, 1], -J[0, 2], -J[1, 2]
    return True
