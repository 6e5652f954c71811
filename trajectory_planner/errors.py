"""Exceptions raised by the core library.

Every error is a ``ValueError`` subclass so that callers can catch bad input in one place; the
message says what is wrong and where (field, joint, segment).
"""


class PlanningError(ValueError):
    """A trajectory request that cannot be planned as given."""


class InfeasibleError(PlanningError):
    """The request is well formed but no trajectory satisfies it (e.g. LSPB cruise velocity)."""


class LimitError(PlanningError):
    """Limits that are not usable (non-positive, NaN, wrong length) or a trajectory over them."""


class SpecError(PlanningError):
    """A plan spec field is missing or malformed; ``field`` names it (``waypoints[2].q``)."""

    def __init__(self, field, message):
        self.field = field
        super().__init__(f'{field}: {message}' if field else message)


class KinematicsError(ValueError):
    """A robot description or a kinematics query that is not valid."""


class BagError(ValueError):
    """A bag cannot be written or read as asked (path, topic, type, file contents)."""


class BagWriteError(BagError):
    """The file system refused a write (disk full, I/O error): the bag keeps what was written
    before, and the writer writes nothing more."""


class TrajectoryRejectedError(PlanningError):
    """A trajectory the executor refuses; ``code`` is the FollowJointTrajectory error code
    (``execution.INVALID_GOAL``, ``INVALID_JOINTS``, ``OLD_HEADER_TIMESTAMP``)."""

    def __init__(self, code, message):
        self.code = int(code)
        super().__init__(message)
