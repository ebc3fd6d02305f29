"""Inverse kinematics: the dof angles that bring a chain's joints nearest given positions.

A fill predicts a pose twice, from the bones' rotations and from the
joints' positions (:mod:`interp.gaps`); the rotations the skeleton can take
nearest both are found here.  Each bone turns by its Euler angles in its
joint frame (only the dofs it has), so a knee stays a hinge.  The angles
solve the damped least squares

    min  Σ_j |p_j(θ) - target_j|²  +  λ |θ - θ₀|²

by Gauss-Newton from the given rotations ``θ₀``: ``λ`` keeps a turn the
positions cannot see (a hand's twist) where it was, and the step small.  The
Jacobian is the rigid one: turning dof ``k`` about its world axis ``a_k``
through its joint moves every joint below by ``a_k × (p_j - pivot_k)``.
"""

from __future__ import annotations

import numpy as np

from . import rotations as rot
from .kinematics import Chain

#: Gauss-Newton steps (on the fills' targets a second one changes the error by under 1 %).
ITERATIONS = 1
#: ``λ`` as a length per radian, a fraction of the chain's RMS bone length: a turn of one radian off the
#: given rotations weighs as much as a joint that far off its target.
DAMPING = 0.09
#: Jacobian entries (frames × dofs × joints × 3) built at once: a chunk of frames at a time.
CHUNK = 2**21


def below(chain: Chain) -> np.ndarray:
    """``(B, B)`` bool: ``[b, j]`` where joint ``j`` is bone ``b``'s end or below it."""
    B = len(chain.parents)
    out = np.zeros((B, B), dtype=bool)
    for j in range(B):
        k = j
        while k >= 0:
            out[k, j] = True
            k = chain.parents[k]
    return out


class _Dofs:
    """The dofs of ``bones`` as angle columns ``(bone, slot)``, parents first, grouped by Euler order."""

    def __init__(self, bones, orders, dof_mask):
        mask = np.asarray(dof_mask, dtype=bool)
        pairs = [(int(b), a) for b in bones for a in rot.axes(orders[b]) if mask[b][a]]
        self.bone = np.array([b for b, _a in pairs], dtype=np.int64)
        self.slot = np.array([a for _b, a in pairs], dtype=np.int64)
        self.groups: dict[str, list[int]] = {}
        #: (order, dof pattern) → bones: the Euler decomposition takes one dof pattern at a time
        self.kinds: dict[tuple, list[int]] = {}
        for b in dict.fromkeys(self.bone.tolist()):
            self.groups.setdefault(orders[b], []).append(b)
            self.kinds.setdefault((orders[b], tuple(mask[b].tolist())), []).append(b)
        #: (order, slot) → the dof columns of that slot in the group and their bones' places in it
        self.columns = {
            (order, a): (np.flatnonzero(np.isin(self.bone, idx) & (self.slot == a)),
                         [idx.index(b) for b in self.bone[np.isin(self.bone, idx) & (self.slot == a)]])
            for order, idx in self.groups.items() for a in range(3)
        }  # fmt: skip

    def __len__(self) -> int:
        return len(self.bone)

    def angles(self, q) -> np.ndarray:
        """The dofs' principal Euler angles ``(N, D)`` of local rotations ``(N, B, 4)``."""
        out = np.zeros(q.shape[:-1] + (3,))
        for (order, mask), idx in self.kinds.items():
            out[:, idx] = rot.quat_to_euler(q[:, idx], order, dof_mask=mask)
        return out[:, self.bone, self.slot]

    def pose(self, q, theta) -> np.ndarray:
        """Local rotations ``(N, B, 4)``: ``q`` with the dofs' bones at angles ``theta`` ``(N, D)``."""
        angles = np.zeros(q.shape[:-1] + (3,))
        angles[:, self.bone, self.slot] = theta
        out = q.copy()
        for order, idx in self.groups.items():
            out[:, idx] = rot.euler_to_quat(angles[:, idx], order)
        return out


def fit(chain: Chain, local, targets, origin, bones, orders, dof_mask, *, every: int = 1,
        iterations: int = ITERATIONS, damping: float = DAMPING) -> np.ndarray:  # fmt: skip
    """The local rotations ``(..., B, 4)`` with those of ``bones`` turned, on their dofs, to bring the
    joints below them nearest ``targets`` ``(..., B, 3)`` (:meth:`Chain.positions`' joints, a root at
    ``origin`` ``(..., 3)``); ``local`` the rotations to start from (on their dofs), ``orders`` and
    ``dof_mask`` ``(B, 3)`` each bone's Euler order and dofs.  Signs follow ``local``.

    ``every`` > 1: axis -3 is time (``(..., L, B, 4)``, a smooth curve and smooth targets) and the angles'
    change is solved on every ``every``-th frame and the last, linearly interpolated between."""
    local = np.asarray(local, dtype=np.float64)
    shape = local.shape
    dofs = _Dofs(bones, orders, dof_mask)
    if not len(dofs):
        return local.copy()
    targets = np.broadcast_to(np.asarray(targets, dtype=np.float64), shape[:-1] + (3,))
    origin = np.broadcast_to(np.asarray(origin, dtype=np.float64), shape[:-2] + (3,))
    flat = local.reshape(-1, shape[-2], 4)
    L = shape[-3] if local.ndim >= 3 else 1
    at = np.unique(np.r_[0:L:every, L - 1]) if every > 1 else np.arange(L)
    if len(at) < L:  # solved on the frames ``at`` of each curve, interpolated between
        sampled = (Ellipsis, at, slice(None), slice(None))
        q = local[sampled].reshape(-1, shape[-2], 4)
        change = _change(chain, q, targets[sampled].reshape(len(q), -1, 3), origin[..., at, :].reshape(-1, 3),
                         dofs, iterations, damping).reshape(shape[:-3] + (len(at), -1))  # fmt: skip
        frames = np.arange(L)
        right = np.clip(np.searchsorted(at, frames, side="right"), 1, len(at) - 1)
        t = ((frames - at[right - 1]) / (at[right] - at[right - 1]))[:, None]
        change = (change[..., right - 1, :] * (1.0 - t) + change[..., right, :] * t).reshape(len(flat), -1)
    else:
        change = _change(chain, flat, targets.reshape(len(flat), -1, 3), origin.reshape(-1, 3), dofs,
                         iterations, damping)  # fmt: skip
    return rot.quat_align(dofs.pose(flat, dofs.angles(flat) + change), flat).reshape(shape)


def _change(chain: Chain, q, targets, origin, dofs: _Dofs, iterations: int, damping: float) -> np.ndarray:
    """The angle changes ``(N, D)`` :func:`fit` solves, a chunk of frames at a time."""
    reach = below(chain)
    joints = np.flatnonzero(reach[dofs.bone].any(axis=0))
    moves = reach[dofs.bone][:, joints].astype(np.float64)  # (D, J): the joints each dof moves
    lengths = np.linalg.norm(chain.offsets, axis=-1)
    scale = float(np.sqrt(np.mean(lengths[lengths > 0] ** 2))) if (lengths > 0).any() else 1.0
    lam = (damping * scale) ** 2
    out = np.empty((len(q), len(dofs)))
    step = max(1, CHUNK // (len(dofs) * len(joints) * 3))
    for lo in range(0, len(q), step):
        part = slice(lo, lo + step)
        out[part] = _solve(chain, q[part], targets[part], origin[part], dofs, joints, moves, iterations, lam)
    return out


def _solve(chain: Chain, q, targets, origin, dofs: _Dofs, joints, moves, iterations: int, lam: float):
    """Gauss-Newton on one chunk of frames ``(N, B, 4)``: the angle changes ``(N, D)``."""
    N, D = len(q), len(dofs)
    theta0 = dofs.angles(q)
    theta = theta0.copy()
    for _ in range(iterations):
        pose = dofs.pose(q, theta)
        world = chain.world(pose)
        pos = chain.positions(world, origin)
        axes = np.empty((N, D, 3))  # each dof's world axis
        angles = np.zeros(q.shape[:-1] + (3,))
        angles[:, dofs.bone, dofs.slot] = theta
        for order, idx in dofs.groups.items():
            parents = chain.parents[idx]
            base = np.broadcast_to(chain.frames[idx], (N, len(idx), 4))
            above = rot.quat_multiply(world[:, np.maximum(parents, 0)], base)
            base = np.where((parents >= 0)[:, None], above, base)
            turned = rot.quat_to_matrix(base)  # W_parent · C, then turned by the slots applied after each
            i, j, k = rot.axes(order)
            for a in (k, j, i):  # L = R_k R_j R_i
                cols, at = dofs.columns[order, a]
                axes[:, cols] = turned[..., a][:, at]
                if a != i:
                    one = np.zeros((N, len(idx), 3))
                    one[..., a] = angles[:, idx, a]
                    turned = turned @ rot.euler_to_matrix(one, order)
        parent = chain.parents[dofs.bone]
        pivots = np.where((parent >= 0)[None, :, None], pos[:, np.maximum(parent, 0)], origin[:, None])
        arm = pos[:, None, joints].transpose(0, 1, 3, 2) - pivots[..., None]  # (N, D, 3, J): p - pivot
        jac = np.empty_like(arm)  # axis × arm, zero for the joints a dof does not move
        for c in range(3):
            c1, c2 = (c + 1) % 3, (c + 2) % 3
            jac[:, :, c] = axes[:, :, c1, None] * arm[:, :, c2] - axes[:, :, c2, None] * arm[:, :, c1]
        jac *= moves[None, :, None, :]
        jac = jac.reshape(N, D, -1)
        residual = (targets[:, joints] - pos[:, joints]).transpose(0, 2, 1).reshape(N, -1, 1)
        normal = jac @ jac.transpose(0, 2, 1) + lam * np.eye(D)
        rhs = jac @ residual - lam * (theta - theta0)[..., None]
        theta = theta + np.linalg.solve(normal, rhs)[..., 0]
    return theta - theta0
