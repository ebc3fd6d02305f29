"""What a viewer sees, bpy-free: one colour per method (:mod:`.palette`, renders and plots alike) and
the camera framing of moving figures (:mod:`.framing`, numpy; ``blender.camera`` keys it)."""
