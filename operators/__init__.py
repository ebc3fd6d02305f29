"""Blender registration: operators, menus, the File Handler and the N-panel.

Each module lists its classes in ``CLASSES`` and may define
``register_properties`` (data properties such as the panel's scene settings)
and ``register_menus`` with their ``unregister_*`` twins; this module
registers them in order and removes them in reverse, so register →
unregister → register leaves Blender clean.
"""

import bpy

from . import fill, io, panel, reduce, render, resample

MODULES = (io, resample, reduce, fill, panel, render)


def register():
    for module in MODULES:
        for cls in module.CLASSES:
            bpy.utils.register_class(cls)
        for hook in ("register_properties", "register_menus"):
            if hasattr(module, hook):
                getattr(module, hook)()


def unregister():
    for module in reversed(MODULES):
        for hook in ("unregister_menus", "unregister_properties"):
            if hasattr(module, hook):
                getattr(module, hook)()
        for cls in reversed(module.CLASSES):
            bpy.utils.unregister_class(cls)
