"""Acclaim ASF/AMC motion capture: the bpy-free format layer.

``skeleton`` and ``motion`` hold the data model, ``asf`` and ``amc`` read and
write the files, ``errors`` has the one exception they raise.  The Blender
side (armature and action building, bpy only) lives in the package ``blender``
and is never imported from here.
"""

from .errors import AcclaimFormatError, AcclaimFormatWarning
from .motion import Motion
from .skeleton import Bone, Root, Skeleton

__all__ = ["AcclaimFormatError", "AcclaimFormatWarning", "Bone", "Motion", "Root", "Skeleton"]
