"""The Blender side of the ASF/AMC format layer (imports bpy; never imported by the bpy-free code).

* ``armature``: ASF skeleton → armature (:func:`~armature.build_armature`; custom
  properties keep the ASF axis frames, dofs, limits and units) and back
  (:func:`~armature.skeleton_from_armature`, :func:`~armature.joint_frames`);
  :func:`~armature.is_acclaim_armature` tells our armatures from any other;
* ``action``: the one reader and writer of pose-bone F-curves, for every
  armature: :func:`~action.read_tracks` / :func:`~action.write_tracks` (bone
  space, one ``foreach_get`` / ``foreach_set`` per curve), and for ours
  :func:`~action.read_channels` / :func:`~action.write_action` (ASF joint-space
  ``Channels`` or quaternions ↔ keys), :func:`~action.joint_clip` and
  :func:`~action.joint_result_tracks` (what Resample & Interpolate runs on and
  writes back); the importer, the AMC exporter, Resample & Interpolate and the
  baseline all key and read through it;
* ``joint_space``: ASF joint space ↔ Blender bone space, pure numpy (no bpy):
  the per-bone conjugation :class:`~joint_space.JointFrames`, root location,
  principal and continuous Euler angles;
* ``import_asf_amc``: ``load(context, filepath, *, …, report)``, what File >
  Import calls (an .asf with any number of .amc, or an .amc onto a matching
  armature; a failed import leaves nothing);
* ``export_amc``: ``save(context, filepath, *, …)``, what File > Export calls
  (the action back in joint space, written as AMC for the original .asf);
* ``baseline``: Blender's own F-curve answer to "keep every (N+1)-th key"
  (:class:`~baseline.BlenderClip`, the ``BLENDER_FCURVE`` baseline), scored like
  the numpy methods.
"""
