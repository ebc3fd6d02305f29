"""Keyframe interpolation of Acclaim motion and what is measured on it, pure numpy (no bpy).

Rotations and angles: ``rotations`` (Euler orders, quaternions, matrices),
``euler`` (rotations → continuous Euler angles, the one algorithm every output
uses), ``joint_space`` (ASF joint space ↔ Blender bone space).

A clip and its keys: ``channels`` (a motion as dense arrays), ``keyframes``
(which frames are kept), ``tracks`` (bone-space tracks of any armature).

Interpolation: ``methods`` (the interpolators and their registry); gap filling:
``gaps`` (refill missing frames per bone), ``pattern`` (fill from a matching
stretch of the same clip), ``glitches`` (find frames to refill).

Key reduction: ``reduce`` (the fewest Bezier keys for a budget or a
tolerance), ``segment_costs`` (its cost tables), ``key_placement`` (its dynamic
programmes), ``sensitivity`` (channel errors → joint errors), ``bezier``
(Blender's Bezier F-curves, evaluated and fitted), ``error_model`` and ``rig``
(forward kinematics of an AMC clip and of any Blender armature).

Measurement: ``kinematics`` (forward kinematics), ``metrics`` (geodesic angle,
MPJPE).
"""
