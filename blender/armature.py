"""ASF skeleton → Blender armature, and back (what the exporter and resampler need).

One Blender bone per ASF bone plus a bone named ``"root"`` for the ASF root.
Root motion goes on that root bone, not on the armature object: the object
stays free for the user to place, scale or parent (as with Blender's BVH
importer), and everything that reads an action back (AMC export, "Resample &
Interpolate") finds all motion on pose bones.

Bone ``b``: head at the parent's end, tail at ``head + s · A · direction ·
length`` (``s`` scale, ``A`` axis change), roll from the ASF ``axis`` frame
(:func:`joint_space.rest_frame`).  Zero-length ASF bones get a tiny length
(1 % of the median bone) along their direction (or the parent's, or up),
and their children are not connected so that they still start exactly at
the ASF joint.  Dof-less bones (``lhipjoint``) are plain bones without curves.

Custom properties, so that bone space ↔ joint space is exact later:

* on each ``Bone`` (armature data, i.e. the rest skeleton):
  ``asf_axis_quat`` (C as w x y z, ASF frame, float64), ``asf_axis``
  (degrees), ``asf_axis_order``, ``asf_dofs`` (``"rx ry rz"``, ``""``),
  ``asf_limits`` (degrees, min max per dof), ``asf_direction``,
  ``asf_length`` (ASF units), ``asf_id``, ``asf_children``; the root bone has
  the root's orientation as axis and its ``order`` as dofs;
* on the ``Armature`` data: ``asf_scale`` (armature units per ASF unit),
  ``asf_axis_matrix`` (A, 9 floats row-major, ASF → Blender), ``asf_file``,
  ``asf_name``, ``asf_version``, ``asf_length_unit``, ``asf_mass_unit``,
  ``asf_angle_unit``, ``asf_root_order``, ``asf_root_axis``,
  ``asf_root_position`` (ASF units), ``asf_root_orientation`` (degrees),
  ``asf_bones`` (file order), ``asf_documentation``.
"""

from __future__ import annotations

import bpy
import numpy as np

from ..interp import rotations
from ..interp.joint_space import JointFrames, axis_frame, rest_frame
from ..io_asf_amc.skeleton import ROTATION_DOFS, Bone, Root, Skeleton

ROOT = "root"
TINY = 0.01  # zero-length bones: this fraction of the median bone length


class SkeletonError(ValueError):
    """An armature of ours whose ASF bones are not all there (renamed or deleted)."""


def check_skeleton(obj) -> None:
    """Raise :class:`SkeletonError` naming the ASF bones ``obj``'s armature lacks (renamed or deleted).

    Bone space ↔ joint space goes through the bones the ASF skeleton names;
    a renamed ``lfemur`` would otherwise surface as ``KeyError 'lfemur'``.
    """
    arm = obj.data
    names = [ROOT, *str(arm.get("asf_bones", "")).split()]
    missing = [n for n in names if n not in arm.bones]
    if missing:
        shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
        raise SkeletonError(
            f"{obj.name}: bone{'s' if len(missing) > 1 else ''} {shown} of its ASF skeleton "
            f"{'are' if len(missing) > 1 else 'is'} missing (renamed or deleted?): give "
            f"{'them their' if len(missing) > 1 else 'it its'} ASF name again"
        )


def is_acclaim_armature(obj) -> bool:
    """Whether ``obj`` is an armature made by this importer (has the ASF properties)."""
    return obj is not None and obj.type == "ARMATURE" and "asf_scale" in obj.data


def rest_pose(skeleton: Skeleton, scale: float, axis_matrix) -> dict[str, tuple]:
    """Per bone (``skeleton.bone_names``): ``(head, tail, rest frame, connect)``, Blender frame."""
    a = np.asarray(axis_matrix, dtype=np.float64)
    lengths = [b.length for b in skeleton.bones.values() if b.length > 0]
    median = float(np.median(lengths)) * scale if lengths else scale
    up = a @ np.array([0.0, 1.0, 0.0])
    root = skeleton.root
    root_head = scale * a @ np.asarray(root.position, dtype=np.float64)
    root_c = a @ axis_frame(skeleton.to_degrees(root.orientation), root.axis)
    out = {ROOT: (root_head, root_head + 0.5 * median * up, rest_frame(up, root_c), False)}
    ends = {ROOT: root_head}
    dirs = {ROOT: up}
    for name in skeleton.bone_names[1:]:
        bone = skeleton.bones[name]
        parent = bone.parent or ROOT
        head = ends[parent]
        d = a @ np.asarray(bone.direction, dtype=np.float64)
        norm = np.linalg.norm(d)
        d = d / norm if norm > 1e-12 else dirs[parent]
        length = bone.length * scale
        ends[name] = head + d * length
        dirs[name] = d
        shown = length if length > 0 else TINY * median
        connect = parent != ROOT and skeleton.bones[parent].length > 0
        c = a @ axis_frame(skeleton.to_degrees(bone.axis), bone.axis_order)
        out[name] = (head, head + d * shown, rest_frame(d, c), connect)
    return out


def build_armature(
    context,
    skeleton: Skeleton,
    *,
    name: str,
    scale: float,
    axis_matrix,
    rotation_mode: str = "QUATERNION",
    use_limits: bool = False,
    created: list | None = None,
):
    """A new armature object for ``skeleton``, linked to the active collection and made active.

    ``rotation_mode`` ``'QUATERNION'`` or ``'NATIVE'`` (each bone's ASF axis
    order).  Every data-block made is appended to ``created`` as soon as it
    exists, so that a failed import can remove it.
    """
    created = [] if created is None else created
    a = np.asarray(axis_matrix, dtype=np.float64)
    arm = bpy.data.armatures.new(name)
    created.append(arm)
    obj = bpy.data.objects.new(name, arm)
    created.append(obj)
    (context.collection or context.scene.collection).objects.link(obj)
    for other in context.view_layer.objects.selected:
        other.select_set(False)
    context.view_layer.objects.active = obj
    obj.select_set(True)

    rest = rest_pose(skeleton, scale, a)
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        for bname, (head, tail, frame, connect) in rest.items():
            eb = arm.edit_bones.new(bname)
            eb.head = head
            eb.tail = tail
            eb.align_roll(frame[:, 2])
            if bname != ROOT:
                eb.parent = arm.edit_bones[skeleton.bones[bname].parent or ROOT]
                eb.use_connect = connect
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")

    _store_properties(arm, skeleton, scale, a)
    orders = {n: (skeleton.root.axis if n == ROOT else skeleton.bones[n].axis_order) for n in rest}
    for pb in obj.pose.bones:
        pb.rotation_mode = "QUATERNION" if rotation_mode == "QUATERNION" else orders[pb.name].upper()
    if use_limits:
        add_limit_constraints(obj, skeleton)
    return obj


def _store_properties(arm, skeleton: Skeleton, scale: float, a: np.ndarray) -> None:
    root = skeleton.root
    arm["asf_scale"] = float(scale)
    arm["asf_axis_matrix"] = [float(v) for v in a.ravel()]
    arm["asf_file"] = str(skeleton.source or "")
    arm["asf_name"] = str(skeleton.name)
    arm["asf_version"] = str(skeleton.version)
    arm["asf_length_unit"] = float(skeleton.length_unit)
    arm["asf_mass_unit"] = float(skeleton.units.get("mass", 1.0))
    arm["asf_angle_unit"] = skeleton.angle_unit
    arm["asf_root_order"] = " ".join(root.order)
    arm["asf_root_axis"] = str(root.axis)
    arm["asf_root_position"] = [float(v) for v in root.position]
    arm["asf_root_orientation"] = [float(v) for v in skeleton.to_degrees(root.orientation)]
    arm["asf_bones"] = " ".join(skeleton.bones)
    arm["asf_documentation"] = str(skeleton.documentation or "")
    children = skeleton.children_of
    entries = [(ROOT, root.orientation, root.axis, tuple(d.lower() for d in root.order), [], None)]
    entries += [(b.name, b.axis, b.axis_order, b.dofs, b.limits, b) for b in skeleton.bones.values()]
    for bname, axis, order, dofs, limits, bone in entries:
        pb = arm.bones[bname]
        deg = skeleton.to_degrees(axis)
        pb["asf_axis"] = [float(v) for v in deg]
        pb["asf_axis_order"] = str(order).upper()
        q = rotations.euler_to_quat(np.radians(deg), str(order).upper())
        pb["asf_axis_quat"] = [float(v) for v in q]
        pb["asf_dofs"] = " ".join(dofs)
        pb["asf_children"] = " ".join(children.get(bname, []))
        if bone is not None:
            lim = [float(v) for pair in limits for v in skeleton.to_degrees(pair)] if limits else []
            pb["asf_limits"] = lim
            pb["asf_direction"] = [float(v) for v in bone.direction]
            pb["asf_length"] = float(bone.length)
            pb["asf_id"] = int(bone.id)


def skeleton_from_armature(obj) -> Skeleton:
    """The ``Skeleton`` an armature was built from, from its custom properties (angles in degrees).

    :class:`SkeletonError` when one of its bones was renamed or deleted.
    """
    check_skeleton(obj)
    arm = obj.data
    root = Root(
        order=tuple(str(arm["asf_root_order"]).split()),
        axis=str(arm["asf_root_axis"]),
        position=np.array(arm["asf_root_position"], dtype=np.float64),
        orientation=np.array(arm["asf_root_orientation"], dtype=np.float64),
    )
    bones: dict[str, Bone] = {}
    for bname in str(arm["asf_bones"]).split():
        b = arm.bones[bname]
        lim = list(b.get("asf_limits", []))
        parent = b.parent.name if b.parent else ROOT
        bones[bname] = Bone(
            id=int(b["asf_id"]),
            name=bname,
            direction=np.array(b["asf_direction"], dtype=np.float64),
            length=float(b["asf_length"]),
            axis=np.array(b["asf_axis"], dtype=np.float64),
            axis_order=str(b["asf_axis_order"]),
            dofs=tuple(str(b["asf_dofs"]).split()),
            limits=[(float(lim[i]), float(lim[i + 1])) for i in range(0, len(lim), 2)],
            parent=parent,
            children=str(b.get("asf_children", "")).split(),
        )
    return Skeleton(
        name=str(arm.get("asf_name", "")),
        version=str(arm.get("asf_version", "1.10")),
        units={"mass": float(arm["asf_mass_unit"]), "length": float(arm["asf_length_unit"]), "angle": "deg"},
        documentation=str(arm.get("asf_documentation", "")),
        root=root,
        bones=bones,
        source=str(arm.get("asf_file", "")) or None,
    )


def joint_frames(obj, skeleton: Skeleton | None = None) -> JointFrames:
    """The bone-space ↔ joint-space conversion of ``obj`` (bones in ``skeleton.bone_names`` order)."""
    skeleton = skeleton_from_armature(obj) if skeleton is None else skeleton
    arm = obj.data
    names = skeleton.bone_names
    axis = np.array([list(arm.bones[n]["asf_axis_quat"]) for n in names], dtype=np.float64)
    rest = np.array([[list(r) for r in arm.bones[n].matrix_local.to_3x3()] for n in names])
    orders = [skeleton.root.axis.upper()] + [skeleton.bones[n].axis_order.upper() for n in names[1:]]
    mask = np.array([[d in [x.lower() for x in skeleton.dofs_of(n)] for d in ROTATION_DOFS] for n in names])
    return JointFrames(
        names=names,
        axis=axis,
        rest=rest,
        root_head=np.array(arm.bones[ROOT].head_local, dtype=np.float64),
        axis_matrix=np.array(arm["asf_axis_matrix"], dtype=np.float64).reshape(3, 3),
        scale=float(arm["asf_scale"]),
        orders=orders,
        dof_mask=mask,
    )


def add_limit_constraints(obj, skeleton: Skeleton) -> int:
    """Limit Rotation constraints (local space) from the ASF ``limits``; returns how many were made.

    Exact when a bone's rest frame is its joint frame up to a signed axis
    permutation (CMU: every bone with dofs): a rotation θ about joint axis i
    is then σθ about bone axis π(i), so the limits carry over with the order
    permuted and signs flipped.  Other bones get none.  Absent dofs are locked.
    """
    frames = joint_frames(obj, skeleton)
    k = rotations.quat_to_matrix(frames.conjugators)
    made = 0
    for b, name in enumerate(frames.names[1:], start=1):
        bone = skeleton.bones[name]
        rot = [d for d in bone.dofs if d.lower() in ROTATION_DOFS]
        if not rot:
            continue
        perm = np.round(k[b])
        if not (np.allclose(np.abs(perm).sum(0), 1) and np.abs(k[b] - perm).max() < 1e-3):
            continue
        limits = dict(zip([d.lower() for d in bone.dofs], bone.limits or [], strict=False))
        con = obj.pose.bones[name].constraints.new("LIMIT_ROTATION")
        con.owner_space = "LOCAL"
        order = ""
        for axis in bone.axis_order.upper():
            i = "XYZ".index(axis)
            j = int(np.argmax(np.abs(perm[:, i])))
            sign = perm[j, i]
            order += "XYZ"[j]
            dof = "r" + axis.lower()
            if dof in limits:
                lo, hi = limits[dof]
            elif dof in [d.lower() for d in rot]:
                continue  # a dof without limits: free
            else:
                lo, hi = 0.0, 0.0  # an absent dof: locked
            lo, hi = sorted((sign * float(skeleton.to_degrees(lo)), sign * float(skeleton.to_degrees(hi))))
            c = "xyz"[j]
            setattr(con, f"use_limit_{c}", True)
            setattr(con, f"min_{c}", np.radians(lo))
            setattr(con, f"max_{c}", np.radians(hi))
        con.euler_order = order
        made += 1
    return made
