"""The link frames of a URDF as robot_state_publisher publishes them on ``/tf`` and
``/tf_static``: one transform per joint, from its parent link to its child link.

A fixed joint's transform is its ``<origin>`` (static); a movable joint's is ``origin @ M(q)``
with M a rotation by q about the joint axis (revolute, continuous) or a translation by q along
it (prismatic). Mimic joints move with their source: ``q = multiplier q_source + offset``.
Composing the transforms from the root link along the chain gives the robot's FK (for DH robots
through the URDF :func:`~.describe.robot_to_urdf` generates, whose link names are the frames'
names). Angles in rad, lengths in m, 4x4 homogeneous transforms of the child in the parent.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import KinematicsError
from .rotations import expm_so3
from .urdf import urdf_joints

__all__ = ['FrameTree']


@dataclass(frozen=True, eq=False)
class FrameTree:
    """The joints of a URDF tree split into fixed and movable ones (see the module docstring).

    ``static``: ``(parent, child, T)`` of every fixed joint. Movable joints, index k:
    ``joint_names[k]``, ``parents[k]``, ``children[k]``, ``origins[k]`` (4x4), ``axes[k]``
    (unit), ``prismatic[k]``; ``sources[k]``, ``multipliers[k]``, ``offsets[k]`` give the joint
    whose position moves it (itself, multiplier 1, offset 0 unless it is a mimic joint).
    """

    static: tuple
    joint_names: tuple
    parents: tuple
    children: tuple
    origins: np.ndarray
    axes: np.ndarray
    prismatic: np.ndarray
    sources: tuple
    multipliers: np.ndarray
    offsets: np.ndarray

    @classmethod
    def from_urdf(cls, source, name=None):
        """The frame tree of a URDF (path or XML string); see :func:`~.urdf.urdf_joints`."""
        joints = urdf_joints(source, name)
        fixed = [j for j in joints if j['type'] == 'fixed']
        moving = [j for j in joints if j['type'] != 'fixed']
        mimic = [j['mimic'] or ('mimic', j['name'], 1.0, 0.0) for j in moving]
        return cls(static=tuple((j['parent'], j['child'], j['origin']) for j in fixed),
                   joint_names=tuple(j['name'] for j in moving),
                   parents=tuple(j['parent'] for j in moving),
                   children=tuple(j['child'] for j in moving),
                   origins=np.array([j['origin'] for j in moving]).reshape(-1, 4, 4),
                   axes=np.array([j['axis'] for j in moving], dtype=float).reshape(-1, 3),
                   prismatic=np.array([j['type'] == 'prismatic' for j in moving], dtype=bool),
                   sources=tuple(m[1] for m in mimic),
                   multipliers=np.array([m[2] for m in mimic], dtype=float),
                   offsets=np.array([m[3] for m in mimic], dtype=float))

    def moving(self, names, q):
        """Transforms of the movable joints whose position (or mimic source) is in ``names``.

        ``names``: joint names, ``q``: their positions (same order). Returns ``(index, T)``:
        the indices k of the joints given (into ``joint_names``, ``parents``, ``children``) and
        their transforms parent -> child, (len(index), 4, 4). Joints not given are left out, as
        robot_state_publisher leaves out joints that a JointState does not carry.
        """
        q = np.asarray(q, dtype=float)
        if q.shape != (len(names),):
            raise KinematicsError(f'frames: {len(names)} joint names but q has shape {q.shape}')
        at = {n: i for i, n in enumerate(names)}
        index = np.array([k for k, s in enumerate(self.sources) if s in at], dtype=int)
        qk = (q[[at[self.sources[k]] for k in index]] * self.multipliers[index]
              + self.offsets[index])
        axes = self.axes[index]
        M = np.broadcast_to(np.eye(4), (index.size, 4, 4)).copy()
        slide = self.prismatic[index]
        M[~slide, :3, :3] = expm_so3(axes[~slide] * qk[~slide, None]).reshape(-1, 3, 3)
        M[slide, :3, 3] = axes[slide] * qk[slide, None]
        return index, self.origins[index] @ M
