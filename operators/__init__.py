"""Blender registration: operators, menus, the File Handler and the N-panel.

Each module lists its classes in ``CLASSES`` and may define ``register_menus``
/ ``unregister_menus``; this module registers them in order and removes them
in reverse, so register → unregister → register leaves Blender clean.
"""

import bpy

from . import io, panel, render, resample

MODULES = (io, resample, panel, render)


def register():
    for module in MODULES:
        for cls in module.CLASSES:
            bpy.utils.register_class(cls)
        if hasattr(module, "register_menus"):
            module.register_menus()


def unregister():
    for module in reversed(MODULES):
        if hasattr(module, "unregister_menus"):
            module.unregister_menus()
        for cls in reversed(module.CLASSES):
            bpy.utils.unregister_class(cls)
