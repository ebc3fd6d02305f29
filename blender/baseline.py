"""Blender's own answer to "keep every (N+1)-th key": the ``BLENDER_FCURVE`` baseline.

What a Blender user gets without this add-on: the clip imported with Euler
pose bones (each bone's ASF axis order, ``rotate_mode='NATIVE'``), every
F-curve (Euler rotations and the root location) thinned to the key frames of
a schedule, each kept key ``BEZIER`` with ``AUTO_CLAMPED`` handles (Blender's
default for new keys), then ``fcurve.update()`` so that Blender computes the
handles itself.  The curves' ``auto_smoothing`` is left as the importer made
it (the preference ``edit.fcurve_new_auto_smoothing``; ``CONT_ACCEL`` in the
factory settings of 4.2 to 5.0).  Blender then evaluates the curves at every dropped
frame (``fcurve.evaluate``, the animation system's own F-curve evaluation) and
:func:`evaluate_pose` brings the pose back to ASF joint space
(``joint_frames``: the rotation Blender shows, not projected on the dofs).
The result is an
:class:`~interp.methods.Interpolation` scored by :mod:`interp.metrics` exactly
like the numpy methods.

Nothing is re-implemented: the curve shapes, handles and evaluation are Blender's.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import bpy
import numpy as np

from ..interp.channels import Channels
from ..interp.keyframes import KeySchedule
from ..interp.methods import Interpolation
from ..interp.tracks import EULER_MODES
from . import compat
from .armature import ROOT, joint_frames
from .fcurves import joint_clip, pose_curves, read_tracks, sample, set_keys

METHOD = "BLENDER_FCURVE"
LABEL = "Blender F-curves"


def keep_keys(action, key_frames, *, interpolation: str = "BEZIER", handle_type: str = "AUTO_CLAMPED") -> int:
    """Thin every F-curve of ``action`` to its keys at ``key_frames`` (Blender frames); returns the count.

    The curves keep their identity (paths, groups, ``auto_smoothing``); the
    kept keys get ``interpolation`` and ``handle_type`` on both sides, and
    ``fcurve.update()`` lets Blender place the handles.  A key frame a curve
    has no key at gets the curve's value there (``fcurve.evaluate``).
    """
    frames = np.asarray(key_frames, dtype=np.float64)
    curves = compat.fcurves(action)
    for fc in curves:
        values = sample(fc, frames)
        set_keys(fc, frames, values, interpolation=interpolation, handle_type=handle_type, update=True)
    return len(curves)


def evaluate_pose(obj, action, times) -> tuple[np.ndarray, np.ndarray | None]:
    """Blender's values of ``action``'s curves at ``times`` as ASF joint-space rotations and root translation.

    Every pose-bone curve is evaluated by Blender (``fcurve.evaluate``) at
    every time; each bone's Euler (in its pose bone's rotation mode) or
    quaternion values become its pose rotation ``B``, then ``L = K⁻¹ B K``
    (:meth:`JointFrames.to_joint`) — the rotation Blender shows, not projected
    on the bone's dofs.  Returns quaternions ``(F, B, 4)`` (bones in ASF
    order) and the root ``tx ty tz`` ``(F, 3)`` (``None`` without location curves).
    """
    times = np.asarray(times, dtype=np.float64)
    for pb in obj.pose.bones:
        if pb.rotation_mode != "QUATERNION" and pb.rotation_mode not in EULER_MODES:
            raise ValueError(
                f"{pb.name}: rotation mode {pb.rotation_mode} is not supported (quaternion or Euler)"
            )
    tracks = read_tracks(obj, pose_curves(action), times, evaluate=True)
    clip = joint_clip(obj, tracks, continuous=False, n_frames=len(times))
    located = any(t.bone == ROOT and t.location is not None for t in tracks)
    return clip.truth, clip.channels.translation if located else None


def fcurve_interpolation(
    obj, action, channels: Channels, schedule: KeySchedule, *, frame_start: float = 1.0
) -> Interpolation:
    """Blender's F-curves on the keys of ``schedule``, evaluated at every frame (``BLENDER_FCURVE``).

    ``action`` holds the whole clip on ``obj`` (Euler pose bones, clip frame
    ``i`` at Blender frame ``frame_start + i``); it is not modified (a copy is
    thinned, evaluated and removed).  ``channels`` is the clip as read from
    the files: keys and copied frames of the result are its values (as for
    every method), the dropped frames Blender's, as rotations
    (:meth:`Interpolation.channels` gives them back as Euler angles).
    """
    d = schedule.dropped
    thinned = action.copy()
    try:
        keep_keys(thinned, frame_start + schedule.keys)
        times = frame_start + np.flatnonzero(d)
        joint, translation = evaluate_pose(obj, thinned, times)
    finally:
        bpy.data.actions.remove(thinned)
    names = joint_frames(obj).names
    idx = [names.index(n) for n in channels.names]
    trans = channels.translation.copy()
    if translation is not None:
        trans[d] = translation
    return Interpolation(METHOD, channels, schedule, trans, _dropped_quats=joint[:, idx])


class BlenderClip:
    """One ASF/AMC clip imported into the current scene with Euler pose bones, for the baseline.

    ``with BlenderClip(asf, amc) as clip: clip.interpolate(channels, schedule)``;
    the armature, its data and actions are removed on exit.
    """

    def __init__(self, asf, amc, *, context=None, frame_start: int = 1):
        from .import_asf_amc import load

        context = context or bpy.context
        messages: list[str] = []
        before = set(bpy.data.actions)
        result = load(
            context,
            str(asf),
            files=[str(asf), str(amc)],
            rotate_mode="NATIVE",
            frame_start=frame_start,
            report=lambda kind, msg: messages.append(msg) if "ERROR" in kind else None,
        )
        if result != {"FINISHED"}:
            raise RuntimeError(f"Blender baseline: could not import {Path(amc).name}: {'; '.join(messages)}")
        self.obj = context.view_layer.objects.active
        self.action = self.obj.animation_data.action
        self.actions = [a for a in bpy.data.actions if a not in before]
        self.frame_start = float(frame_start)

    @staticmethod
    def describe() -> str:
        """What the baseline is, for the report's notes (Markdown, one paragraph)."""
        smoothing = bpy.context.preferences.edit.fcurve_new_auto_smoothing
        return (
            f"*Blender F-curves*: Blender {bpy.app.version_string}'s own answer — the clip imported with "
            "Euler bones (ASF axis order), only the keys kept on every rotation and root location F-curve, "
            f"Bezier with auto-clamped handles (auto smoothing `{smoothing}`), evaluated by Blender at "
            "every frame."
        )

    def interpolate(self, channels: Channels, schedule: KeySchedule) -> Interpolation:
        return fcurve_interpolation(self.obj, self.action, channels, schedule, frame_start=self.frame_start)

    def decimate(self, channels: Channels, keep: float) -> SimpleNamespace:
        """Graph Editor > Decimate (``RATIO``, ``factor = 1 - keep``) on a copy of the clip's action.

        Returns ``keys`` (keyframe points of the decimated rotation and
        location F-curves), ``kept`` (their fraction of the source's on the
        same curves), ``rotations`` ``(F, B, 4)`` in ASF joint space and
        ``translation`` ``(F, 3)`` as Blender evaluates the copy at every
        frame of ``channels`` (bones in its order), and ``seconds`` (the
        operator's).  The copy is removed.
        """
        from .decimate import decimate
        from .reduce import channel_layout, keyframe_points

        layout = channel_layout(pose_curves(self.action))
        copy, seconds = decimate(self.obj, self.action, keep=keep)
        try:
            keys = keyframe_points(copy, layout)
            times = self.frame_start + np.arange(channels.n_frames)
            joint, translation = evaluate_pose(self.obj, copy, times)
        finally:
            bpy.data.actions.remove(copy)
        names = joint_frames(self.obj).names
        idx = [names.index(n) for n in channels.names]
        trans = channels.translation.copy() if translation is None else translation
        source_keys = keyframe_points(self.action, layout)
        return SimpleNamespace(keys=keys, kept=keys / source_keys, rotations=joint[:, idx],
                               translation=trans, seconds=seconds)  # fmt: skip

    @staticmethod
    def describe_decimate() -> str:
        """Decimate's note in the report (Markdown, one paragraph)."""
        return (
            f"*Blender Decimate*: Blender {bpy.app.version_string}'s Graph Editor > Key > Decimate, ratio "
            "mode (factor = 1 − budget), run headless on every rotation and root location F-curve of the "
            "clip imported with Euler bones (ASF axis order), evaluated by Blender at every frame; its "
            "keys kept are its keyframe points as a fraction of the source action's on the same curves."
        )

    def remove(self) -> None:
        if self.obj is None:
            return
        arm = self.obj.data
        bpy.data.objects.remove(self.obj)
        if arm.users == 0:
            bpy.data.armatures.remove(arm)
        for action in self.actions:
            if action.users == 0 or action.use_fake_user:
                bpy.data.actions.remove(action)
        self.obj = None

    def __enter__(self) -> BlenderClip:
        return self

    def __exit__(self, *exc) -> None:
        self.remove()
