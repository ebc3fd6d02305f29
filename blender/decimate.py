"""Blender's own key reduction as a baseline: Graph Editor > Key > Decimate (``bpy.ops.graph.decimate``).

Decimate removes keys curve by curve (each F-curve on its own, the handles
refitted), by ratio (``factor``: the fraction of keys removed) or by error
margin.  It is an editor operator, so it runs in a Graph Editor: the first
area of the current window is turned into one for the call and back after
(``temp_override``), headless too (the bpy module has a window).

The source is never touched: a copy of the action is put on a temporary
linked duplicate of the armature in a temporary scene, so that the Graph
Editor shows those curves and nothing else; the window's scene, the area's
type, the duplicate and the scene are restored or removed whatever happens.
The decimated copy is returned (the caller keeps or removes it).
"""

from __future__ import annotations

import time

import bpy

from . import compat


class DecimateError(RuntimeError):
    """Decimate cannot run here (no window with an area)."""


def decimate(obj, action, *, keep: float | None = None, error: float | None = None, name: str = ""):
    """A copy of ``action`` (animating armature ``obj``) decimated by Blender; returns ``(copy, seconds)``.

    ``keep``: the fraction of keys kept (``mode='RATIO'``, ``factor = 1 - keep``);
    ``error``: ``mode='ERROR'``, ``remove_error_margin=error`` (F-curve value units).
    ``seconds``: the operator's own time.
    """
    if (keep is None) == (error is None):
        raise ValueError("give exactly one of keep, error")
    wm = bpy.context.window_manager
    if not wm.windows or not wm.windows[0].screen.areas:
        raise DecimateError("Decimate needs a window with an area (read_homefile(use_factory_startup=True))")
    win = wm.windows[0]
    area = win.screen.areas[0]
    old_scene, old_type = win.scene, area.type
    copy = action.copy()
    copy.name = name or f"{action.name}.decimated"
    scene = bpy.data.scenes.new("mocap_decimate")
    dup = obj.copy()
    try:
        scene.collection.objects.link(dup)
        compat.assign_action(dup, copy)
        win.scene = scene
        area.type = "GRAPH_EDITOR"
        space = area.spaces.active
        space.dopesheet.show_only_selected = False
        space.dopesheet.show_hidden = True
        region = next(r for r in area.regions if r.type == "WINDOW")
        options = {"mode": "RATIO", "factor": 1.0 - keep} if keep is not None else {
            "mode": "ERROR", "remove_error_margin": error}  # fmt: skip
        with bpy.context.temp_override(window=win, area=area, region=region):
            bpy.ops.graph.reveal()
            bpy.ops.graph.select_all(action="SELECT")
            start = time.perf_counter()
            bpy.ops.graph.decimate(**options)
            seconds = time.perf_counter() - start
    except BaseException:
        bpy.data.actions.remove(copy)
        raise
    finally:
        area.type = old_type
        win.scene = old_scene
        bpy.data.objects.remove(dup)
        bpy.data.scenes.remove(scene)
    return copy, seconds
