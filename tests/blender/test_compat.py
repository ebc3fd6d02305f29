"""The compatibility module on every Blender of the matrix (4.2, 4.5, 5.0)."""


def _armature(bpy):
    data = bpy.data.armatures.new("Rig")
    obj = bpy.data.objects.new("Rig", data)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def test_fcurves_on_a_new_action(blender):
    bpy, ext = blender
    compat = ext.sub("blender.compat")
    obj = _armature(bpy)
    action = bpy.data.actions.new("Walk")
    assert compat.fcurves(action) == []
    fc = compat.new_fcurve(action, 'pose.bones["hip"].location', index=2, group="hip")
    fc.keyframe_points.add(3)
    fc.keyframe_points.foreach_set("co", [1, 0.0, 2, 1.0, 3, 4.0])
    fc.update()
    compat.assign_action(obj, action)
    assert obj.animation_data.action == action
    curves = compat.fcurves(action)
    assert [c.data_path for c in curves] == ['pose.bones["hip"].location']
    assert curves[0].group.name == "hip"
    assert curves[0].evaluate(3) == 4.0
    if compat.SLOTTED_ACTIONS:
        assert obj.animation_data.action_slot is not None


def test_video_and_engine_settings(blender):
    bpy, ext = blender
    compat = ext.sub("blender.compat")
    scene = bpy.context.scene
    compat.set_video_output(scene)
    assert scene.render.image_settings.file_format == "FFMPEG"
    assert scene.render.ffmpeg.format == "MPEG4" and scene.render.ffmpeg.codec == "H264"
    compat.set_image_output(scene)
    assert scene.render.image_settings.file_format == "PNG"
    scene.render.engine = compat.eevee_engine()
    assert scene.render.engine.startswith("BLENDER_EEVEE")
    assert compat.has_ffmpeg()
