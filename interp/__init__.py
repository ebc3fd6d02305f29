"""Keyframe interpolation of Acclaim motion, pure numpy (no bpy).

``rotations`` (Euler/quaternion/matrix math), ``euler`` (rotations →
continuous Euler angles, for every output), ``channels`` (a motion as dense
arrays), ``keyframes`` (which frames are kept), ``methods`` (the
interpolators and their registry), ``tracks`` (the same on bone-space
tracks), ``joint_space`` (ASF joint space ↔ Blender bone space),
``kinematics`` (forward kinematics) and ``metrics`` (geodesic angle, MPJPE).
"""
