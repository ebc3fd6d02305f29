"""An independent forward kinematics straight from the ASF/AMC text, for the tests.

Deliberately shares nothing with the extension (no ``interp``, no parser):
its own tiny ASF/AMC reading and rotation matrices, so that a convention
error in the extension cannot cancel out here.

    world_b = world_parent · C_b · L_b · C_b⁻¹
    joint_b = joint_parent + world_b · direction_b · length_b

``C_b`` the ASF ``axis`` angles, ``L_b`` the AMC dof angles, both composed
in the bone's axis order (``XYZ``: x first, ``Rz · Ry · Rx``); the root
joint is the AMC ``tx ty tz`` with ``world_root = C · L · C⁻¹`` (orientation
as ``C``).  Positions come out in the ASF frame and units.
"""

from __future__ import annotations

import math

import numpy as np


def _rot(axis: str, deg):
    a = np.radians(np.asarray(deg, dtype=np.float64))
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    if axis == "x":
        m = [[o, z, z], [z, c, -s], [z, s, c]]
    elif axis == "y":
        m = [[c, z, s], [z, o, z], [-s, z, c]]
    else:
        m = [[c, -s, z], [s, c, z], [z, z, o]]
    return np.moveaxis(np.array(m), (0, 1), (-2, -1))


def _compose(angles: dict, order: str, shape=()):
    """``R = R_last · … · R_first`` for ``order`` (first letter applied first)."""
    m = np.broadcast_to(np.eye(3), shape + (3, 3)).copy()
    for axis in order.lower():
        m = _rot(axis, angles.get(axis, np.zeros(shape))) @ m
    return m


def read_asf(path):
    """Minimal ASF: {bone: dict(direction, length, axis, order, dofs, parent)}, root dict, units."""
    lines = [ln.split("#")[0].strip() for ln in open(path, encoding="utf-8", errors="replace")]
    lines = [ln for ln in lines if ln]
    units = {"length": 1.0, "angle": "deg"}
    root = {"order": [], "axis": "XYZ", "position": np.zeros(3), "orientation": np.zeros(3)}
    bones, parents, children = {}, {}, {}
    section, cur = None, None
    for ln in lines:
        tok = ln.split()
        key = tok[0].lower()
        if key.startswith(":"):
            section = key[1:]
            continue
        if section == "units" and key in ("length", "angle"):
            units[key] = float(tok[1]) if key == "length" else tok[1].lower()[:3]
        elif section == "root":
            if key == "order":
                root["order"] = [t.lower() for t in tok[1:]]
            elif key == "axis":
                root["axis"] = tok[1].upper()
            elif key in ("position", "orientation"):
                root[key] = np.array([float(t) for t in tok[1:4]])
        elif section == "bonedata":
            if key == "begin":
                cur = {"dofs": [], "order": "XYZ", "axis": np.zeros(3)}
            elif key == "end":
                bones[cur["name"]] = cur
            elif key == "name":
                cur["name"] = tok[1]
            elif key == "direction":
                cur["direction"] = np.array([float(t) for t in tok[1:4]])
            elif key == "length":
                cur["length"] = float(tok[1])
            elif key == "axis":
                cur["axis"] = np.array([float(t) for t in tok[1:4]])
                cur["order"] = tok[4].upper()
            elif key == "dof":
                cur["dofs"] = [t.lower() for t in tok[1:]]
        elif section == "hierarchy" and key not in ("begin", "end"):
            children[tok[0]] = tok[1:]
            for child in tok[1:]:
                parents[child] = tok[0]
    for name, bone in bones.items():
        bone["parent"] = parents[name]
    if units["angle"] == "rad":
        for bone in bones.values():
            bone["axis"] = np.degrees(bone["axis"])
        root["orientation"] = np.degrees(root["orientation"])
    order = ["root"]
    queue = ["root"]
    while queue:
        n = queue.pop(0)
        for c in children.get(n, []):
            order.append(c)
            queue.append(c)
    return {"bones": bones, "root": root, "units": units, "order": order}


def read_amc(path, asf):
    """Minimal AMC: {bone: (F, n) array} in ASF dof order, values in degrees."""
    degrees = True
    frames: list[dict] = []
    for ln in open(path, encoding="utf-8", errors="replace"):
        ln = ln.split("#")[0].strip()
        if not ln:
            continue
        if ln.startswith(":"):
            if ln.upper().startswith(":RADIANS"):
                degrees = False
            continue
        tok = ln.split()
        if len(tok) == 1 and tok[0].isdigit():
            frames.append({})
        else:
            frames[-1][tok[0]] = [float(t) for t in tok[1:]]
    names = frames[0].keys()
    out = {n: np.array([f[n] for f in frames]) for n in names}
    if not degrees:
        for n, v in out.items():
            dofs = asf["root"]["order"] if n == "root" else asf["bones"][n]["dofs"]
            for j, d in enumerate(dofs):
                if d.startswith("r"):
                    v[:, j] = np.degrees(v[:, j])
    return out


def joint_positions(asf, amc, frames=None):
    """World joint positions, ASF frame and units: {bone: (F, 3) end point}, plus "root"."""
    n_frames = len(next(iter(amc.values())))
    sel = np.arange(n_frames) if frames is None else np.asarray(frames)
    shape = (len(sel),)
    root = asf["root"]
    r = amc["root"][sel]
    cols = {d: r[:, j] for j, d in enumerate(root["order"])}
    trans = np.stack([cols.get(d, np.zeros(shape)) for d in ("tx", "ty", "tz")], -1)
    c = _compose(dict(zip("xyz", root["orientation"], strict=True)), root["axis"])
    lr = _compose({d[1]: v for d, v in cols.items() if d.startswith("r")}, root["axis"], shape)
    world = {"root": c @ lr @ c.T}
    ends = {"root": trans}
    heads = {"root": trans}
    for name in asf["order"][1:]:
        bone = asf["bones"][name]
        c = _compose(dict(zip("xyz", bone["axis"], strict=True)), bone["order"])
        if bone["dofs"] and name in amc:
            v = amc[name][sel]
            angles = {d[1]: v[:, j] for j, d in enumerate(bone["dofs"]) if d.startswith("r")}
        else:
            angles = {}
        lb = _compose(angles, bone["order"], shape)
        w = world[bone["parent"]] @ c @ lb @ c.T
        world[name] = w
        heads[name] = ends[bone["parent"]]
        ends[name] = heads[name] + bone["length"] * (w @ bone["direction"])
    return heads, ends


def metres_per_unit(asf) -> float:
    return 0.0254 / asf["units"]["length"]


def to_blender(points, asf):
    """ASF frame (units) → Blender (metres): (x, y, z) → (x, −z, y) · 0.0254 / length."""
    p = np.asarray(points) * metres_per_unit(asf)
    return np.stack((p[..., 0], -p[..., 2], p[..., 1]), -1)


assert math.isclose(metres_per_unit({"units": {"length": 0.45}}), 0.0254 / 0.45)
