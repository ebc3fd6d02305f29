"""The Blender side of the ASF/AMC format layer (imports bpy; never imported by the bpy-free code).

* ``joint_space``: ASF joint space ↔ Blender bone space, pure numpy;
* ``armature``: ASF skeleton → armature (custom properties keep the ASF frames), and back;
* ``action``: joint-space ``Channels`` → action keys (``write_action``) and back (``read_channels``);
* ``import_asf_amc.load`` / ``export_amc.save``: what the File > Import/Export operators call.
"""
