"""Type stubs of the extension module squeal._squeal (re-exported by squeal)."""

from os import PathLike
from typing import Any, Literal, Mapping, Sequence

import numpy as np
import numpy.typing as npt

__version__: str

Backend = Literal["ode", "engine"]
Values = Sequence[float] | npt.NDArray[np.float64] | float | str
"""Grid values: numbers, one number, or text as the CLI reads it ("FROM:TO:STEP", "A,B,C")."""

class Scene:
    """A validated scene: the model, its time span and solver settings, plus the keys set."""

    @staticmethod
    def load(path: str | PathLike[str]) -> Scene:
        """Read and validate a scene file (SceneError names its file, line, column and key)."""
    @staticmethod
    def parse(text: str, path: str = "<string>") -> Scene:
        """Parse and validate scene text; `path` names it in messages."""
    @staticmethod
    def build(path: str = "<python>", **tables: Any) -> Scene:
        """A scene from keyword arguments, one per table of a scene file (model="pad3",
        pad={...}, support={...}, contact={...}, friction={...}, bodies=[...], springs=[...],
        contacts=[...], disc={...}, solver={...}): validated as a file is."""
    def set(self, key: str, value: float) -> Scene:
        """Set a numeric key (`friction.mu`, `contact.k[1]`, `springs.NAME.k`) by the
        scene's rules, as `--set` does; returns the scene itself."""
    def describe(self) -> str:
        """What the scene describes, as `squeal check` prints it."""
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> str: ...
    @property
    def source(self) -> str:
        """The scene text with the keys set written in."""
    @property
    def overrides(self) -> dict[str, float]: ...
    @property
    def t_end(self) -> float: ...
    @property
    def output_dt(self) -> float: ...
    @property
    def columns(self) -> list[str]:
        """timeseries.csv's columns: t, each body's x, y, theta, vx, vy, omega, each contact."""
    @property
    def contacts(self) -> list[str]: ...
    @property
    def bodies(self) -> list[str]: ...
    def run(
        self,
        backend: Backend = "ode",
        t_end: float | None = None,
        output_dt: float | None = None,
        transient: float = 0.0,
    ) -> RunResult:
        """Run the scene as `squeal run` does (the GIL released; Ctrl-C raises
        KeyboardInterrupt). `t_end` and `output_dt` are the keys `t_end` and
        `solver.output_dt` for this run; `transient` cuts the force spectra."""
    def stability(self, mu: Values | None = None) -> StabilityResult:
        """Complex eigenvalues about the static equilibrium with friction (`squeal
        stability`); with `mu`, also the eigenvalue loci over those coefficients."""
    def cycle(self, t_from: float | None = None) -> Analysis:
        """The limit cycle the scene settles into after `t_from` s (`squeal cycle`): cycle.json
        as `report`, one period as cycle.csv holds it as `table` (None when it decays)."""
    def bifurcation(self, key: str, values: Values, jobs: int | None = None) -> Analysis:
        """Equilibria, Hopf points, folds and cycle branches over `key` (`squeal bifurcation`)."""
    def sweep(
        self,
        axes: Mapping[str, Values],
        jobs: int | None = None,
        backend: Backend = "ode",
        transient: float = 0.0,
        max_steps: int = 1000000,
    ) -> Analysis:
        """The scene run at every point of the grid `axes` (`squeal sweep`)."""

class RunResult:
    """A finished run: every sample as numpy arrays, and summary.json's fields."""

    t: npt.NDArray[np.float64]
    states: dict[str, npt.NDArray[np.float64]]
    """State columns by timeseries.csv's name ("pad.x", "pad.omega", ...)."""
    forces: dict[str, npt.NDArray[np.float64]]
    """Each contact's normal force over the pretension, N/P0, by contact name."""
    @property
    def summary(self) -> dict[str, Any]:
        """summary.json's fields, computed on first access (the spectra: two FFTs, GIL
        released) and the same dict after."""
    backend: str

class StabilityResult:
    """Modes at the scene's friction (None where the analysis failed, see report["error"])."""

    eigenvalues: npt.NDArray[np.complex128] | None
    growth_rates: npt.NDArray[np.float64] | None
    growth_bounds: npt.NDArray[np.float64] | None
    frequencies_hz: npt.NDArray[np.float64] | None
    damping_ratios: npt.NDArray[np.float64] | None
    mode_shapes: npt.NDArray[np.complex128] | None
    """One row per mode, one column per free coordinate (`coordinates`)."""
    coordinates: list[str]
    verdict: str | None
    mechanism: str | None
    mu: float | None
    report: dict[str, Any]
    """stability.json's fields."""
    loci: dict[str, Any] | None

class Analysis:
    """A cycle, bifurcation or sweep: its JSON file's fields and its CSV's columns."""

    kind: Literal["cycle", "decays", "bifurcation", "sweep"]
    report: dict[str, Any]
    table: dict[str, npt.NDArray[np.float64] | list[str]] | None

def table(backend: Backend = "ode") -> list[dict[str, int | float | None]]:
    """The paper's Table 1 reproduced (`squeal table`): table1.csv's rows by its columns."""
