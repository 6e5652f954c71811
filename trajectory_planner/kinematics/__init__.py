"""Serial kinematic chains: DH and URDF loaders, FK, Jacobian, singularities and IK.

Conventions: lengths in metres, angles in radians, transforms are 4x4 homogeneous matrices of a
frame in the base frame, quaternions are ``(x, y, z, w)``. The geometric Jacobian is 6 x n with
rows ``vx vy vz wx wy wz`` (tool-frame origin velocity and angular velocity, both in the base
frame).

Modules: :mod:`.rotations` (transforms, quaternions, rotation vectors), :mod:`.dh` and
:mod:`.urdf` (chain elements from DH tables and URDF), :mod:`.codegen` (generated FK/Jacobian
code), :mod:`.robot` (:class:`Robot`), :mod:`.ik` (inverse kinematics), :mod:`.loaders` (robot
files and the builtin robots).
"""

from ..limits import JointLimits
from .ik import IKResult, solve_ik
from .loaders import ROBOTS_DIR, builtin_robots, load_robot, load_urdf, robot_from_dict
from .robot import BATCH_BLOCK, SINGULAR_TOL, Robot, Singularity
from .rotations import (
    dh_modified,
    dh_standard,
    expm_so3,
    matrix_from_quaternion,
    planar_angle,
    quaternion_from_matrix,
    rot_x,
    rot_z,
    rotation_vector,
    rpy_matrix,
    trans,
    xyz_rpy,
)

__all__ = [
    'ROBOTS_DIR', 'SINGULAR_TOL', 'BATCH_BLOCK',
    'Robot', 'JointLimits', 'Singularity', 'IKResult', 'solve_ik',
    'robot_from_dict', 'load_urdf', 'builtin_robots', 'load_robot',
    'rot_x', 'rot_z', 'trans', 'rpy_matrix', 'xyz_rpy', 'dh_modified', 'dh_standard',
    'quaternion_from_matrix', 'matrix_from_quaternion', 'rotation_vector', 'expm_so3',
    'planar_angle',
]
