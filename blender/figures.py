"""Figures that render: a proxy mesh per armature, coloured per method.

Armature objects never appear in a final render, so every compared armature
gets a generated low-poly mesh (one octahedron per bone, Blender's own bone
shape) with one vertex group per bone and an Armature modifier: it follows
the pose exactly, costs ~6 vertices per bone, and is built with numpy +
``foreach_set``.  Workbench draws it in the figure's object colour
(``shading.color_type = 'OBJECT'``): the capture grey, each method the colour
of :mod:`..view.palette` (the same as in the report's plots); an alpha
below 1 draws it see-through (the capture's ghost in a superimposed
layout).  A ground plane with a grid (or a tile per figure side by side)
gives the travel a reference.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..view import palette

COLLECTION = "Mocap Comparison"  # every generated helper object lives here
PROXY_SUFFIX = ".proxy"
GROUND_COLOR = (0.93, 0.93, 0.92)  # sRGB
GRID_COLOR = (0.80, 0.81, 0.82)
BACKGROUND_COLOR = (0.82, 0.85, 0.89)
GHOST_ALPHA = 0.4  # the capture in a superimposed layout
OUTLINE_COLOR = (0.1, 0.1, 0.1)
WORLD = "Mocap background"


@dataclass
class Figure:
    """One compared performer: its armature, its label, its method and kept keys.

    ``method`` is an interp method id (``None`` = the capture itself);
    ``keys`` the scene frames that were kept as keys (marked in the video).
    """

    armature: bpy.types.Object
    label: str
    method: str | None = None
    keys: frozenset[int] = field(default_factory=frozenset)
    alpha: float = 1.0

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        """Scene-linear object colour with alpha (what ``object.color`` stores)."""
        return (*palette.srgb_to_linear(palette.color(self.method)), float(self.alpha))


def helper_collection(scene, name: str = COLLECTION):
    """The collection of generated objects (created and linked to ``scene`` when missing)."""
    coll = bpy.data.collections.get(name)
    if coll is None:
        coll = bpy.data.collections.new(name)
    if scene.collection.children.get(coll.name) is None:
        scene.collection.children.link(coll)
    return coll


def clear_helpers(name: str = COLLECTION, *, collection: bool = False) -> None:
    """Remove every generated object (and its data) so a set-up can be rebuilt; the collection too
    with ``collection``."""
    coll = bpy.data.collections.get(name)
    if coll is None:
        return
    stores = (
        (bpy.types.Mesh, "meshes"),
        (bpy.types.Curve, "curves"),
        (bpy.types.Camera, "cameras"),
        (bpy.types.Light, "lights"),
    )
    for obj in list(coll.objects):
        data = obj.data
        action = obj.animation_data.action if obj.animation_data else None
        if obj.type == "ARMATURE":  # a cell's copy plays the user's own action: never ours to remove
            action = None
        bpy.data.objects.remove(obj, do_unlink=True)
        for kind, store in stores:
            if isinstance(data, kind) and data.users == 0:
                getattr(bpy.data, store).remove(data)
        if action is not None and action.users == 0:
            bpy.data.actions.remove(action)
    if collection:
        bpy.data.collections.remove(coll)


# --- geometry ----------------------------------------------------------------------------


def _rest_matrices(armature_data) -> tuple[np.ndarray, np.ndarray]:
    """Rest matrices ``(B, 4, 4)`` (armature space) and lengths ``(B,)`` of all bones."""
    n = len(armature_data.bones)
    m = np.empty(n * 16, dtype=np.float32)
    armature_data.bones.foreach_get("matrix_local", m)
    lengths = np.empty(n, dtype=np.float32)
    armature_data.bones.foreach_get("length", lengths)
    return m.reshape(n, 4, 4).transpose(0, 2, 1), lengths  # foreach_get is column-major


# Octahedron in bone space (y along the bone): head, four waist vertices, tail.
_OCTA_FACES = np.array(
    [[0, 2, 1], [0, 3, 2], [0, 4, 3], [0, 1, 4], [5, 1, 2], [5, 2, 3], [5, 3, 4], [5, 4, 1]],
    dtype=np.int32,
)


def octahedra(matrices, lengths, *, waist=0.2, thickness=0.13, min_radius=0.012, max_radius=0.06):
    """Vertices ``(B*6, 3)`` and triangles ``(B*8, 3)`` of one octahedron per bone.

    The waist sits at ``waist`` of the bone's length with a radius of
    ``thickness × length`` clamped to ``[min_radius, max_radius]`` (armature
    units), so short hand and toe bones stay visible and long ones slender.
    """
    n = len(lengths)
    L = np.asarray(lengths, dtype=np.float64)
    r = np.clip(thickness * L, min_radius, max_radius)
    y = waist * L
    local = np.zeros((n, 6, 4))
    local[:, :, 3] = 1.0
    local[:, 1] = np.stack([r, y, 0 * r, 1 + 0 * r], axis=1)
    local[:, 2] = np.stack([0 * r, y, -r, 1 + 0 * r], axis=1)
    local[:, 3] = np.stack([-r, y, 0 * r, 1 + 0 * r], axis=1)
    local[:, 4] = np.stack([0 * r, y, r, 1 + 0 * r], axis=1)
    local[:, 5, 1] = L
    verts = np.einsum("bij,bvj->bvi", np.asarray(matrices, dtype=np.float64), local)[..., :3]
    faces = _OCTA_FACES[None] + 6 * np.arange(n, dtype=np.int32)[:, None, None]
    return verts.reshape(-1, 3), faces.reshape(-1, 3)


def mesh_from_arrays(name: str, verts, faces, *, quads: bool = False):
    """A new mesh from numpy vertices and triangles (or quads), with ``foreach_set``."""
    verts = np.asarray(verts, dtype=np.float32).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int32)
    corners = 4 if quads else 3
    faces = faces.reshape(-1, corners)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(verts))
    mesh.vertices.foreach_set("co", verts.ravel())
    mesh.loops.add(faces.size)
    mesh.loops.foreach_set("vertex_index", faces.ravel())
    mesh.polygons.add(len(faces))
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, corners, dtype=np.int32))
    if (
        "loop_total" in mesh.polygons.bl_rna.properties
        and not mesh.polygons.bl_rna.properties["loop_total"].is_readonly
    ):
        mesh.polygons.foreach_set("loop_total", np.full(len(faces), corners, dtype=np.int32))
    mesh.update(calc_edges=True)
    mesh.validate(clean_customdata=False)
    return mesh


def build_proxy(figure: Figure, collection=None, *, name: str | None = None, **shape):
    """The renderable mesh of ``figure``: octahedra skinned to its armature, in its colour.

    Parented to the armature (object transforms and sideways offsets carry
    over), deformed by an Armature modifier; rebuilt when called again.
    """
    arm = figure.armature
    of = name or arm.name
    name = of + PROXY_SUFFIX
    old = bpy.data.objects.get(name)
    if old is not None:
        old_mesh = old.data
        bpy.data.objects.remove(old, do_unlink=True)
        if old_mesh.users == 0:
            bpy.data.meshes.remove(old_mesh)
    bones = arm.data.bones
    matrices, lengths = _rest_matrices(arm.data)
    verts, faces = octahedra(matrices, lengths, **shape)
    obj = bpy.data.objects.new(name, mesh_from_arrays(name, verts, faces))
    (collection or bpy.context.scene.collection).objects.link(obj)
    for b, bone in enumerate(bones):
        group = obj.vertex_groups.new(name=bone.name)
        group.add(range(6 * b, 6 * b + 6), 1.0, "REPLACE")
    mod = obj.modifiers.new("Armature", "ARMATURE")
    mod.object = arm
    mod.use_vertex_groups = True
    mod.use_bone_envelopes = False
    obj.parent = arm
    obj.matrix_parent_inverse.identity()
    obj.color = figure.rgba
    obj.data.materials.append(figure_material())
    obj.hide_select = True
    obj["mocap_figure_of"] = of
    return obj


def ground(
    scene, z: float, center, size: float, *, spacing: float = 1.0, line: float = 0.015, collection=None
):
    """A ground plane at height ``z`` with grid lines every ``spacing``: two objects.

    ``size`` is the side of the square around ``center`` (x, y).  The grid is
    geometry (thin quads just above the plane), so Workbench draws it in the
    object colour like everything else.
    """
    coll = collection or scene.collection
    cx, cy = float(center[0]), float(center[1])
    h = size / 2
    plane = mesh_from_arrays(
        "Ground",
        [[cx - h, cy - h, z], [cx + h, cy - h, z], [cx + h, cy + h, z], [cx - h, cy + h, z]],
        [[0, 1, 2, 3]],
        quads=True,
    )
    ticks = np.arange(np.ceil((-h) / spacing), np.floor(h / spacing) + 1) * spacing
    w = line / 2
    zz = z + 0.002
    quads = []
    for t in ticks:  # a few dozen lines: one quad each
        x, y = cx + t, cy + t
        quads.append([[x - w, cy - h, zz], [x + w, cy - h, zz], [x + w, cy + h, zz], [x - w, cy + h, zz]])
        quads.append([[cx - h, y - w, zz], [cx + h, y - w, zz], [cx + h, y + w, zz], [cx - h, y + w, zz]])
    quads = np.asarray(quads, dtype=np.float32)
    grid = mesh_from_arrays(
        "Ground grid", quads.reshape(-1, 3), np.arange(len(quads) * 4).reshape(-1, 4), quads=True
    )
    objects = []
    for mesh, rgb in ((plane, GROUND_COLOR), (grid, GRID_COLOR)):
        obj = bpy.data.objects.new(mesh.name, mesh)
        coll.objects.link(obj)
        obj.color = (*palette.srgb_to_linear(rgb), 1.0)
        obj.hide_select = True
        objects.append(obj)
    return objects


def tile(name: str, centre, width: float, *, depth: float = 1.2, collection=None):
    """A ground tile ``width`` × ``depth`` (x × y) centred at world ``centre``: one figure's floor."""
    x, y, z = (float(v) for v in centre)
    w, d = 0.55 * width, depth / 2
    mesh = mesh_from_arrays(
        name, [[x - w, y - d, z], [x + w, y - d, z], [x + w, y + d, z], [x - w, y + d, z]], [[0, 1, 2, 3]],
        quads=True,
    )  # fmt: skip
    obj = bpy.data.objects.new(name, mesh)
    (collection or bpy.context.scene.collection).objects.link(obj)
    obj.color = (*palette.srgb_to_linear(GROUND_COLOR), 1.0)
    obj.hide_select = True
    return obj


MATERIAL = "Mocap figure"


def figure_material():
    """One shared material for EEVEE/Cycles: base colour and alpha from the object colour.

    Workbench ignores it (it draws ``object.color`` directly).
    """
    mat = bpy.data.materials.get(MATERIAL)
    if mat is not None:
        return mat
    mat = bpy.data.materials.new(MATERIAL)
    if mat.node_tree is None:  # 4.x; 5.0 materials always have nodes
        mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    info = nodes.new("ShaderNodeObjectInfo")
    links.new(info.outputs["Color"], bsdf.inputs["Base Color"])
    if "Alpha" in info.outputs:
        links.new(info.outputs["Alpha"], bsdf.inputs["Alpha"])
    bsdf.inputs["Roughness"].default_value = 0.6
    if hasattr(mat, "surface_render_method"):
        mat.surface_render_method = "BLENDED"
    return mat


def setup_look(scene, set_value=setattr, *, shadows: bool = True, aa: str | None = None) -> None:
    """Workbench shading for figures: object colours, studio light, optional soft shadows.

    Standard view transform, so that rendered colours are the palette's.
    Every change goes through ``set_value(owner, attr, value)`` (the render
    job's, which restores them afterwards).
    """
    shading = scene.display.shading
    set_value(shading, "light", "STUDIO")
    with contextlib.suppress(TypeError):  # a build without Blender's studio lights
        set_value(shading, "studio_light", "paint.sl")  # soft and neutral: a light ground stays light
    for attr, value in (
        ("color_type", "OBJECT"), ("show_cavity", False), ("show_object_outline", True),
        ("object_outline_color", OUTLINE_COLOR), ("show_xray", False), ("show_shadows", shadows),
        ("shadow_intensity", 0.35), ("show_specular_highlight", True), ("show_backface_culling", False),
    ):  # fmt: skip
        set_value(shading, attr, value)
    set_value(scene.display, "shadow_focus", 0.6)  # soft edges
    set_value(scene.display, "shadow_shift", 0.1)
    set_value(scene.display, "light_direction", (-0.4, 0.62, 0.67))  # view space: shadows fall back, right
    set_value(scene.display, "render_aa", aa or "FXAA")
    set_value(scene.view_settings, "view_transform", "Standard")
    set_value(scene.view_settings, "look", "None")
    set_value(scene.view_settings, "exposure", 0.0)
    set_value(scene.view_settings, "gamma", 1.0)
    set_value(scene.display_settings, "display_device", "sRGB")
    world = scene.world
    if world is None:
        world = bpy.data.worlds.get(WORLD) or bpy.data.worlds.new(WORLD)
        set_value(scene, "world", world)
    set_value(world, "color", palette.srgb_to_linear(BACKGROUND_COLOR))
