"""Inverse kinematics (interp.inverse_kinematics) on a real CMU skeleton: the joints of the independent FK
(tests/fk_reference.py) as targets, from a pose turned off them."""

import fk_reference as ref
import numpy as np
import pytest
from conftest import MOCAP, need_shared

from mocap_interp.interp import inverse_kinematics as ik
from mocap_interp.interp import kinematics
from mocap_interp.interp import rotations as rot
from mocap_interp.interp.channels import Channels
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf

FRAMES = np.arange(600, 640)


@pytest.fixture(scope="module")
def punches():
    asf, amc = need_shared(MOCAP / "135-martialArts.asf"), need_shared(MOCAP / "135_06-martialArts.amc")
    skeleton = read_asf(asf)
    ch = Channels.from_motion(skeleton, read_amc(amc, skeleton))
    fk_asf = ref.read_asf(asf)
    _heads, ends = ref.joint_positions(fk_asf, ref.read_amc(amc, fk_asf), FRAMES)
    targets = np.stack([ends[n] for n in ch.names], axis=1)  # (F, B, 3), ASF units
    origin = np.asarray(skeleton.root.position) + ch.translation[FRAMES]
    return skeleton, ch, kinematics.chain(skeleton, ch.names), targets, origin


def _turned(ch, degrees, seed=0):
    """The clip's rotations at FRAMES with every dof turned by up to ``degrees``: still on the dofs."""
    noise = np.random.default_rng(seed).uniform(-degrees, degrees, ch.euler[FRAMES].shape) * ch.dof_mask
    off = ch.copy()
    off.euler[FRAMES] += noise
    return off.quaternions()[FRAMES]


def _positions(chain, local, origin):
    return chain.positions(chain.world(local), origin)


def test_the_fit_brings_a_turned_pose_onto_the_independent_joints(punches):
    skeleton, ch, chain, targets, origin = punches
    start = _turned(ch, 2.0)
    every = list(range(ch.n_bones))
    before = np.linalg.norm(_positions(chain, start, origin) - targets, axis=-1).max()
    assert before > 0.5  # ASF units (2.8 cm)
    out = ik.fit(chain, start, targets, origin, every, ch.orders, ch.dof_mask, iterations=6, damping=1e-4)
    after = np.linalg.norm(_positions(chain, out, origin) - targets, axis=-1)
    # the rigid Jacobian right: Gauss-Newton converges, quadratically, onto the capture's joints
    assert after.max() < 1e-5, (before, after.max())
    # a one-dof knee and a two-dof wrist stay on their dofs
    for name in ("ltibia", "rradius", "lhand", "rclavicle"):
        b = ch.index(name)
        assert not ch.dof_mask[b].all()
        e = rot.quat_to_euler(out[:, b], ch.orders[b])
        assert np.abs(e[:, ~ch.dof_mask[b]]).max() < 1e-9, name


def test_the_damping_keeps_a_turn_the_joints_cannot_see(punches):
    """The fingers' end bone turned about its own length moves no joint: the fit leaves it where it
    started, and joints already on their targets leave the pose as it is."""
    skeleton, ch, chain, targets, origin = punches
    truth = ch.quaternions()[FRAMES]
    same = ik.fit(chain, truth, _positions(chain, truth, origin), origin, range(ch.n_bones), ch.orders,
                  ch.dof_mask)  # fmt: skip
    assert np.abs(same - truth).max() < 1e-12
    start = _turned(ch, 2.0, seed=1)
    out = ik.fit(chain, start, targets, origin, range(ch.n_bones), ch.orders, ch.dof_mask)
    head = ch.index("head")  # an end bone: its rotation moves its own end only, its twist nothing
    bone = kinematics.rest_offsets(skeleton, ch.names)[head]
    axis = rot.quat_multiply(rot.quat_conjugate(start[:, head]), out[:, head])[:, 1:]
    frame = rot.quat_to_matrix(chain.frames[head])
    along = np.abs(axis @ frame.T @ (bone / np.linalg.norm(bone)))  # the turn's part about the bone
    assert along.max() < 0.05 * np.abs(axis).max()


def test_a_smooth_curve_fitted_every_few_frames_is_the_curve_fitted_at_each(punches):
    """A right arm turned off the capture by a constant angle on every dof (a smooth error, as a fill's):
    solved on every fourth frame, the changes interpolated between, the joints come as near as solved at
    every frame."""
    skeleton, ch, chain, targets, origin = punches
    arm = [ch.index(n) for n in ("rhumerus", "rradius", "rwrist", "rhand", "rfingers", "rthumb")]
    off = ch.copy()
    off.euler[:, arm] += 6.0 * ch.dof_mask[arm]
    q = off.quaternions()[FRAMES][None]  # (1, L, B, 4): axis -3 is time

    def error(local):
        return np.linalg.norm(_positions(chain, local[0], origin) - targets, axis=-1)[:, arm].mean()

    full = ik.fit(chain, q, targets[None], origin[None], arm, ch.orders, ch.dof_mask)
    sparse = ik.fit(chain, q, targets[None], origin[None], arm, ch.orders, ch.dof_mask, every=4)
    assert error(full) < 0.2 * error(q)
    assert error(sparse) < 1.02 * error(full)
    assert np.allclose(sparse[0, ::4], full[0, ::4], atol=1e-12)  # the frames solved: as solved alone
