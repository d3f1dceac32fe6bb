"""squeal from Python: the minimal-order brake-squeal models of Sen & Singh (3-DOF pad and
its prior 2-DOF model) on two backends, with numpy results equal to the CLI's files.

    >>> import squeal
    >>> scene = squeal.Scene.load("scenes/paper/case4.toml")
    >>> r = scene.run()                  # r.t, r.forces["leading"], r.states["pad.x"], r.summary
    >>> scene.stability().eigenvalues    # complex numpy array, one per mode
    >>> squeal.table()                   # the rows of table1.csv
"""

from ._errors import OutputError, SceneError, SimulationError, SquealError
from ._squeal import Analysis, RunResult, Scene, StabilityResult, __version__, table

__all__ = [
    "Analysis",
    "OutputError",
    "RunResult",
    "Scene",
    "SceneError",
    "SimulationError",
    "SquealError",
    "StabilityResult",
    "__version__",
    "table",
]
