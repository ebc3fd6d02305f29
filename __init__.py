"""mocap_interp: Acclaim ASF/AMC motion capture in Blender, and the study of
keyframe interpolation on it (Linear/Bezier Euler, SLERP, Bezier SLERP, …).

The package root imports nothing from Blender at module level, so that the
bpy-free layers (``io_asf_amc`` format modules, ``interp``) can be used with
plain Python and numpy.  Blender registration lives in ``operators``.
"""


def register():
    from . import operators

    operators.register()


def unregister():
    from . import operators

    operators.unregister()
