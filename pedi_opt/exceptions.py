"""Exception hierarchy of pedi_opt: one root, subclasses that carry context."""


class PediOptError(Exception):
    """Root of every error pedi_opt raises on purpose."""


class ProblemFileError(PediOptError):
    """A problem, sweep or solution file is missing, malformed or physically impossible.

    The message is one line naming the file and the field.
    """


class RobotModelError(PediOptError):
    """A robot cannot be loaded or lacks something a kick needs (frame, limit, posture)."""


class FrameNotFound(RobotModelError):
    """A named frame does not exist in the robot model."""

    def __init__(self, name: str, available: list[str]):
        self.name = name
        self.available = available
        shown = ", ".join(available[:12]) + (" ..." if len(available) > 12 else "")
        super().__init__(f"frame '{name}' not found in the robot model (frames: {shown})")


class UnreachableTarget(PediOptError):
    """An inverse-kinematics target cannot be reached within the joint limits."""

    def __init__(self, message: str, residual: float):
        self.residual = residual
        super().__init__(message)
