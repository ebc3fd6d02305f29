"""rotations.Arcs (slerp's arc computed once per segment) gives slerp's values exactly, and the
curves built on it give the plain De Casteljau / squad formulas on the gathered points."""

import numpy as np
from conftest import MOCAP, need_shared

from mocap_interp.interp import keyframes, methods
from mocap_interp.interp import rotations as R
from mocap_interp.interp.channels import Channels, euler_to_quats
from mocap_interp.io_asf_amc.amc import read_amc
from mocap_interp.io_asf_amc.asf import read_asf


def test_arcs_equal_slerp():
    rng = np.random.default_rng(3)
    q0 = R.quat_normalize(rng.normal(size=(50, 7, 4)))
    q1 = R.quat_normalize(rng.normal(size=(50, 7, 4)))
    q1[0] = q0[0]  # identical ends: the lerp branch
    q1[1] = -q0[1]
    index = rng.integers(0, 50, 400)
    t = rng.uniform(-0.5, 1.5, (400, 1))
    for shortest in (True, False):
        got = R.Arcs(q0, q1, shortest=shortest)(index, t)
        assert np.array_equal(got, R.slerp(q0[index], q1[index], t, shortest=shortest))


def test_curves_equal_their_plain_formulas():
    skeleton = read_asf(str(need_shared(MOCAP / "131-dance.asf")))
    ch = Channels.from_motion(skeleton, read_amc(str(need_shared(MOCAP / "131_04-dance.amc")), skeleton))
    s = keyframes.uniform(ch.n_frames, 20)
    keys, frames = s.keys, np.flatnonzero(s.dropped)
    Q = euler_to_quats(ch.euler[keys], ch.orders)
    sp = methods.SPHERE
    bez = methods.BezierCurve(keys, Q, sp)
    cr = methods.CatmullRomCurve(keys, Q, sp)
    sq = methods.SquadCurve(keys, Q, sp)
    seg = s.segment[frames]
    t = sp.per_frame((frames - keys[seg]) / (keys[seg + 1] - keys[seg]), bez.P)
    P = bez.P
    plain = methods._de_casteljau(sp, P[seg], bez.a[seg], bez.b[seg + 1], P[seg + 1], t)
    assert np.array_equal(bez(frames), plain)
    plain = methods._de_casteljau(sp, P[seg], cr.after[seg], cr.before[seg], P[seg + 1], t)
    assert np.array_equal(cr(frames), plain)
    q = sp.lerp(P[seg], P[seg + 1], t, shortest=False)
    r = sp.lerp(sq.s[seg], sq.s[seg + 1], t, shortest=False)
    assert np.array_equal(sq(frames), sp.lerp(q, r, 2.0 * t * (1.0 - t), shortest=False))
    lin = methods.LinearCurve(keys, Q, sp)
    assert np.array_equal(lin(frames), sp.lerp(P[seg], P[seg + 1], t))
