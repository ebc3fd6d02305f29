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
