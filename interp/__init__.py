"""Keyframe interpolation of Acclaim motion, pure numpy (no bpy).

``rotations`` (Euler/quaternion/matrix math), ``channels`` (a motion as dense
arrays), ``keyframes`` (which frames are kept), ``methods`` (the
interpolators and their registry), ``kinematics`` (forward kinematics) and
``metrics`` (geodesic angle, MPJPE).
"""
