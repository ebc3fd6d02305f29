"""The one place for Blender API differences between 4.2 LTS, 4.4 and 5.0.

* Actions: 4.2/4.3 have ``action.fcurves``; 4.4 adds slotted actions (slots,
  layers, strips, channelbags) and keeps ``action.fcurves`` as a proxy; 5.0
  removes ``Action.fcurves``/``groups``.  Everything here goes through
  :func:`channelbag` so that callers see one ``fcurves`` collection.
* Video output: 5.0 has ``image_settings.media_type`` that must be ``'VIDEO'``
  before ``file_format = 'FFMPEG'``.
* The EEVEE engine id: ``BLENDER_EEVEE_NEXT`` in 4.2–4.5, ``BLENDER_EEVEE`` in 5.0.

Imports bpy: only for the Blender side (never from ``interp`` or the format layer).
"""

from __future__ import annotations

import bpy

SLOTTED_ACTIONS = "slots" in bpy.types.Action.bl_rna.properties
SLOT_NAME = "Slot"


def eevee_engine() -> str:
    """The render engine id of EEVEE in this Blender."""
    items = bpy.types.RenderSettings.bl_rna.properties["engine"].enum_items.keys()
    return "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in items else "BLENDER_EEVEE"


def _slot_for(action, id_type: str = "OBJECT"):
    for slot in action.slots:
        if slot.target_id_type in {id_type, "UNSPECIFIED"}:
            return slot
    return action.slots.new(id_type=id_type, name=SLOT_NAME)


def channelbag(action, *, id_type: str = "OBJECT", ensure: bool = True):
    """What holds the F-curves of ``action`` (its first object slot on 4.4+).

    Returns an object with ``fcurves`` (``.new(data_path, index=, group_name=)``,
    iteration, ``.remove``) and ``groups``; on 4.2/4.3 the action itself.
    """
    if not SLOTTED_ACTIONS:
        return action
    if not ensure and not action.slots:
        return None
    slot = _slot_for(action, id_type)
    if not ensure:
        for layer in action.layers:
            for strip in layer.strips:
                bag = strip.channelbag(slot)
                if bag is not None:
                    return bag
        return None
    layer = action.layers[0] if action.layers else action.layers.new("Layer")
    strip = layer.strips[0] if layer.strips else layer.strips.new(type="KEYFRAME")
    return strip.channelbag(slot, ensure=True)


def fcurves(action) -> list:
    """All F-curves of ``action`` (empty list when it has none)."""
    bag = channelbag(action, ensure=False)
    return [] if bag is None else list(bag.fcurves)


def new_fcurve(action, data_path: str, index: int = 0, group: str = ""):
    """A new F-curve on ``action``, in group ``group`` (created when needed)."""
    bag = channelbag(action)
    if not SLOTTED_ACTIONS:
        return bag.fcurves.new(data_path, index=index, action_group=group)
    fcurve = bag.fcurves.new(data_path, index=index)  # 4.4/4.5 take no group here
    if group:
        fcurve.group = bag.groups.get(group) or bag.groups.new(group)
    return fcurve


def assign_action(obj, action) -> None:
    """Make ``action`` the active action of ``obj`` (and its slot on 4.4+)."""
    adt = obj.animation_data or obj.animation_data_create()
    adt.action = action
    if SLOTTED_ACTIONS and action is not None:
        slot = _slot_for(action, obj.id_type)
        if adt.action_slot != slot:
            adt.action_slot = slot


def set_video_output(scene, *, codec: str = "H264", container: str = "MPEG4") -> None:
    """Render to an MP4 (H.264) movie, on 4.2 as on 5.0."""
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):
        settings.media_type = "VIDEO"
    settings.file_format = "FFMPEG"
    ffmpeg = scene.render.ffmpeg
    ffmpeg.format = container
    ffmpeg.codec = codec
    ffmpeg.constant_rate_factor = "HIGH"
    ffmpeg.ffmpeg_preset = "GOOD"


def set_image_output(scene, file_format: str = "PNG") -> None:
    """Render still images (PNG by default), on 4.2 as on 5.0."""
    settings = scene.render.image_settings
    if hasattr(settings, "media_type"):
        settings.media_type = "IMAGE"
    settings.file_format = file_format


def has_ffmpeg() -> bool:
    """Whether this Blender build can write movies."""
    return bool(getattr(bpy.app, "build_options", None) and bpy.app.build_options.codec_ffmpeg)


def sequencer_strips(scene):
    """The sequencer's top-level strips of ``scene`` (``strips`` in 4.4+, ``sequences`` before)."""
    editor = scene.sequence_editor or scene.sequence_editor_create()
    return editor.strips if hasattr(editor, "strips") else editor.sequences
