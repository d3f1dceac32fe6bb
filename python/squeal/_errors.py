"""The exceptions of squeal: each carries the CLI's message and its exit-code class."""


class SquealError(Exception):
    """Any failure reported by squeal; ``exit_code`` is the CLI's exit code for it."""

    exit_code: int = 3


class SceneError(SquealError, ValueError):
    """Bad input (exit code 2): a scene file, a key of ``set`` or an argument.

    ``file``, ``line``, ``column`` and ``key`` say where, when known (else None).
    """

    exit_code = 2
    file: "str | None" = None
    line: "int | None" = None
    column: "int | None" = None
    key: "str | None" = None


class SimulationError(SquealError, RuntimeError):
    """A run or an analysis that failed (exit code 3): the message says where and why."""

    exit_code = 3


class OutputError(SquealError, OSError):
    """An output that could not be written (exit code 1)."""

    exit_code = 1
