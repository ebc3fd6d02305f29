"""The Blender side of the study (bpy): runs on armature actions and the comparison scene.

* ``resample``: Resample & Interpolate on an armature's action (plan, run,
  tag the result, arrange the comparison copies);
* ``comparison``, ``figures``, ``camera``: the comparison scene (proxy
  figures per armature, labels, a camera that keeps everyone in frame);
* ``render``: the render driver (checks, MP4/PNG output, the ``cli.py
  render`` job);
* ``baseline``: Blender's own F-curves on the same keys, scored like the
  numpy methods.

Operators in ``operators/`` call these; nothing here registers UI.
"""
