"""The Blender side (bpy): ASF/AMC in and out of Blender, F-curve I/O, and the work on armature actions.

Import and export:

* ``armature``: ASF skeleton → armature (custom properties keep the ASF axis
  frames, dofs, limits and units) and back; :func:`~armature.is_acclaim_armature`
  tells our armatures from any other;
* ``import_asf_amc``: ``load(context, filepath, *, …, report)``, what File >
  Import calls (an .asf with any number of .amc, or an .amc onto a matching
  armature; a failed import leaves nothing);
* ``export_amc``: ``save(context, filepath, *, …)``, what File > Export calls.

F-curves: ``fcurves``, the one reader and writer of pose-bone F-curves for
every armature (bone-space tracks, ASF joint-space channels; one
``foreach_get`` / ``foreach_set`` per curve); ``compat``, the one place for
the Blender 4.2 / 4.4 / 5.0 API differences.

The work on actions and the comparison scene:

* ``resample`` (Resample & Interpolate), ``reduce`` (Reduce Keys), ``fill``
  (Fill Gaps, Find Glitches): plan, run, write the result;
* ``comparison``, ``figures``, ``camera``: the comparison scene (proxy
  figures, labels, a camera that keeps everyone in frame); ``render``, the
  render driver;
* ``baseline`` (Blender's own F-curves on the same keys) and ``decimate``
  (Blender's Graph Editor Decimate), scored like the numpy methods.

Operators in ``operators/`` call these; nothing here registers UI.  The
bpy-free pieces these build on live in ``io_asf_amc``, ``interp`` and ``view``.
"""
