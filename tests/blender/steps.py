"""What the Blender tests do as a user does: import files, resample, read the state of the data, draw a panel.

Shared by the test files of this folder (a test file never imports another)."""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import SimpleNamespace

import fk_reference as fk
import numpy as np

FK_TOL = 1e-5  # metres


def import_files(bpy, *paths, **options):
    """``import_anim.asf`` on files of one folder, as the file browser passes them."""
    paths = [Path(p) for p in paths]
    return bpy.ops.import_anim.asf(
        filepath=str(paths[0]),
        directory=str(paths[0].parent),
        files=[{"name": p.name} for p in paths],
        **options,
    )


def armature(bpy):
    (obj,) = [o for o in bpy.data.objects if o.type == "ARMATURE"]
    return obj


def fk_error(bpy, obj, asf_path, amc_path, *, step=10, frame_start=1, frame_step=1):
    """Max distance (m) between the pose-bone heads/tails and the independent FK, every ``step`` frames."""
    asf = fk.read_asf(asf_path)
    amc = fk.read_amc(amc_path, asf)
    n = (len(amc["root"]) + frame_step - 1) // frame_step
    samples = np.arange(0, n, step)
    heads, tails = fk.joint_positions(asf, amc, samples * frame_step)
    scene = bpy.context.scene
    worst = 0.0
    mw = obj.matrix_world
    for i, s in enumerate(samples):
        scene.frame_set(int(frame_start + s))
        for name in asf["order"][1:]:
            pb = obj.pose.bones[name]
            got_t = np.array(mw @ pb.tail)
            got_h = np.array(mw @ pb.head)
            want_t = fk.to_blender(tails[name][i], asf)
            want_h = fk.to_blender(heads[name][i], asf)
            if asf["bones"][name]["length"] > 0:
                worst = max(worst, np.linalg.norm(got_t - want_t))
            worst = max(worst, np.linalg.norm(got_h - want_h))
        root = np.array(mw @ obj.pose.bones["root"].head)
        worst = max(worst, np.linalg.norm(root - fk.to_blender(heads["root"][i], asf)))
    return worst


def import_clip(bpy, asf, amc, **options):
    result = bpy.ops.import_anim.asf(
        filepath=str(asf), directory=str(Path(asf).parent),
        files=[{"name": Path(asf).name}, {"name": Path(amc).name}], **options,
    )  # fmt: skip
    assert result == {"FINISHED"}
    return bpy.context.view_layer.objects.active


def action_hash(ext, action) -> str:
    """Hash of every key coordinate, handle, interpolation of ``action``'s curves."""
    h = hashlib.sha256()
    for fc in sorted(ext.sub("blender.compat").fcurves(action), key=lambda f: (f.data_path, f.array_index)):
        h.update(f"{fc.data_path}[{fc.array_index}]".encode())
        points = fc.keyframe_points
        for prop, n, dtype in (("co", 2, np.float32), ("handle_left", 2, np.float32),
                               ("handle_right", 2, np.float32), ("interpolation", 1, np.int32)):  # fmt: skip
            buf = np.empty(n * len(points), dtype=dtype)
            points.foreach_get(prop, buf)
            h.update(buf.tobytes())
    return h.hexdigest()


def resample(bpy, **props):
    props.setdefault("compare", "NONE")
    return bpy.ops.anim.mocap_resample(**props)


def state(bpy, ext):
    counts = {n: len(getattr(bpy.data, n)) for n in ("objects", "armatures", "actions")}
    hashes = {a.name: action_hash(ext, a) for a in bpy.data.actions}
    objs = {o.name: (o.animation_data.action.name if o.animation_data and o.animation_data.action else None)
            for o in bpy.data.objects}  # fmt: skip
    return counts, hashes, objs


class PanelLayout:
    """Records what a panel draws (headless Blender has no UI to draw into)."""

    def __init__(self, log):
        self.log = log

    def __getattr__(self, name):
        def call(*args, **kwargs):
            self.log.append((name, args, kwargs))
            if name == "operator":
                return SimpleNamespace()
            return self

        return call

    def __setattr__(self, name, value):
        object.__setattr__(self, name, value)


def evaluated_pose(bpy, ext, obj, frames):
    """Joint-space rotations (F', B, 4) and root head (F', 3) of ``obj`` as Blender evaluates it."""
    arm = ext.sub("blender.armature")
    rot = ext.sub("interp.rotations")
    jf = arm.joint_frames(obj)
    names = jf.names
    bones = obj.data.bones
    order = [bones.find(n) for n in names]
    parent = [bones.find(bones[n].parent.name) if bones[n].parent else -1 for n in names]
    rest = np.array([np.array(b.matrix_local)[:3, :3] for b in bones])
    scene = bpy.context.scene
    n_bones = len(bones)
    buf = np.empty(16 * n_bones, dtype=np.float32)
    local = np.empty((len(frames), len(names), 3, 3))
    heads = np.empty((len(frames), 3))
    for i, f in enumerate(frames):
        scene.frame_set(int(f))
        ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        ev.pose.bones.foreach_get("matrix", buf)
        pose = buf.reshape(n_bones, 4, 4).transpose(0, 2, 1).astype(np.float64)  # column-major
        for j, (b, p) in enumerate(zip(order, parent, strict=True)):
            m = pose[b, :3, :3]
            if p >= 0:  # P_b = P_p · R_p⁻¹ · R_b · B
                m = rest[b].T @ rest[p] @ pose[p, :3, :3].T @ m
            else:
                m = rest[b].T @ m
            local[i, j] = m
        heads[i] = pose[order[0], :3, 3]
    bone_q = rot.matrix_to_quat(local)
    return jf.to_joint(bone_q), heads, jf


def blender_points(bpy, obj, names, frames) -> np.ndarray:
    """World heads then tails (cm) of ``names`` as Blender poses ``obj`` at ``frames``."""
    scene = bpy.context.scene
    scale = 100.0 * scene.unit_settings.scale_length
    out = []
    for f in frames:
        scene.frame_set(int(f))
        mw = np.array(obj.matrix_world)
        pts = [np.array(obj.pose.bones[n].head) for n in names] + [
            np.array(obj.pose.bones[n].tail) for n in names
        ]
        pts = np.c_[np.array(pts), np.ones(len(pts))] @ mw.T
        out.append(pts[:, :3] * scale)
    return np.array(out)
