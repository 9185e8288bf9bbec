"""Type stubs of the compiled module ``eft._eft`` (re-exported by ``eft``)."""

import os
from typing import Any, Iterable, Iterator, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt
from typing_extensions import Self, final

_Path = Union[str, "os.PathLike[str]"]
_F64 = npt.NDArray[np.float64]
# One float per actuator (mass), actuator 0 first, for every N (the SDOF too).
_PerActuator = tuple[float, ...]
_Ground = Union[float, Sequence[float]]

__all__ = [
    "Config",
    "ConfigError",
    "Controller",
    "ControllerOutput",
    "EftError",
    "EftFileNotFoundError",
    "EftIOError",
    "InterlockError",
    "InternalError",
    "NumericalError",
    "OutputExistsError",
    "Record",
    "RecordError",
    "RunResult",
    "STEP_FIELDS",
    "SUPPORTED_MASSES",
    "StepResult",
    "Stepper",
    "UnknownKeyError",
    "__version__",
    "analyze",
    "batch",
    "compare",
    "comparison_set",
    "config_docs",
    "default_config_toml",
    "envelope",
    "linear_model",
    "presets",
    "read_mcap",
    "run",
    "run_all",
    "sdof_response",
    "summary",
    "table",
    "write_mcap",
]

__version__: str
SUPPORTED_MASSES: tuple[int, ...]
STEP_FIELDS: tuple[str, ...]

class EftError(Exception):
    """Base class of every error eft raises."""

class RecordError(EftError, ValueError):
    """A ground-motion record could not be read or processed."""

class ConfigError(EftError, ValueError):
    """A configuration does not parse, has an unknown key, or a value out of range."""

class UnknownKeyError(ConfigError, KeyError):
    """A configuration key that does not exist (also a KeyError)."""

class NumericalError(EftError):
    """The run stopped: divergence, or a substep RK4 cannot integrate."""

class InterlockError(EftError):
    """An interlock tripped and the caller asked for trips to be errors."""

class EftIOError(EftError, OSError):
    """Reading or writing a file failed."""

class EftFileNotFoundError(EftIOError, FileNotFoundError):
    """A file to read does not exist."""

class OutputExistsError(EftIOError, FileExistsError):
    """An output file exists and overwrite was not asked for."""

class InternalError(EftError):
    """A bug in eft (including a Rust panic)."""

@final
class Record:
    """A uniformly sampled ground-acceleration record in SI units (m/s^2, s)."""

    @staticmethod
    def read(
        path: _Path,
        *,
        format: Optional[str] = None,
        units: Optional[str] = None,
        dt: Optional[float] = None,
        from_s: Optional[float] = None,
        to_s: Optional[float] = None,
        scale: Optional[float] = None,
        pga_g: Optional[float] = None,
        resample_dt: Optional[float] = None,
    ) -> Record:
        """Read a record file and prepare it as ``eft run`` does with the same flags."""
    @staticmethod
    def from_array(
        accel: npt.ArrayLike, dt: float, *, units: str = "m/s2", name: str = "<array>"
    ) -> Record:
        """A record from samples in memory."""
    @property
    def dt(self) -> float:
        """Sample interval (s)."""
    @property
    def accel(self) -> _F64:
        """The acceleration samples (m/s^2), a new read-only array."""
    @property
    def time(self) -> _F64:
        """Time of each sample (s)."""
    @property
    def npts(self) -> int:
        """Number of samples."""
    @property
    def duration(self) -> float:
        """Duration (npts - 1) * dt (s)."""
    @property
    def provenance(self) -> dict[str, Any]:
        """Where the record came from and what was done to it."""
    def segment(self, from_s: float, to_s: float) -> Record:
        """The samples with from_s <= t <= to_s, times re-based to 0."""
    def scale(self, factor: float) -> Record:
        """Every sample times ``factor``."""
    def scale_to_pga(self, pga_g: float) -> Record:
        """Scaled to a peak ground acceleration of ``pga_g`` (in g)."""
    def resample(self, dt: float) -> Record:
        """Resampled linearly to interval ``dt`` (s)."""
    def __len__(self) -> int: ...
    def __eq__(self, other: object) -> bool: ...

@final
class Config:
    """The configuration of a run, the same schema as the ``eft`` command's TOML."""

    def __new__(cls) -> Self:
        """The built-in default configuration."""
    @staticmethod
    def from_toml(text: str, path: str = "<string>") -> Config:
        """Parse TOML text as ``eft run --config`` parses a file."""
    @staticmethod
    def load(path: _Path) -> Config:
        """Read a TOML configuration file."""
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Config:
        """A configuration from a dict of sections."""
    def to_toml(self) -> str:
        """The resolved configuration as TOML."""
    def to_dict(self) -> dict[str, Any]:
        """The configuration as a dict of sections."""
    def validate(self) -> None:
        """Check every value and that RK4 can integrate the loop."""
    def keys(self) -> list[str]:
        """Every key, as "section.key"."""
    @property
    def masses(self) -> int:
        """Number of masses of the specimen."""
    def copy(self) -> Config:
        """A copy."""
    def __getitem__(self, key: str) -> Any: ...
    def __setitem__(self, key: str, value: Any) -> None:
        """Set one key; the value is checked at once."""
    def __delitem__(self, key: str) -> None:
        """Keys cannot be removed: raises TypeError (UnknownKeyError for no such key)."""
    def __contains__(self, key: object) -> bool: ...
    def __iter__(self) -> Iterator[str]: ...
    def __len__(self) -> int: ...
    def get(self, key: str, default: Any = None) -> Any:
        """The value of ``key``, or ``default`` when it is not a key."""
    def update(self, other: Any = None, **kwargs: Any) -> None:
        """Set several keys, all or nothing."""
    def items(self) -> list[tuple[str, Any]]:
        """Every (key, value) pair."""
    def values(self) -> list[Any]:
        """Every value."""
    def setdefault(self, key: str, default: Any = None) -> Any:
        """The value of ``key`` (every key has one)."""
    def pop(self, key: str, default: Any = None) -> None:
        """Keys cannot be removed: raises TypeError."""
    def popitem(self) -> None:
        """Keys cannot be removed: raises TypeError."""
    def clear(self) -> None:
        """Keys cannot be removed: raises TypeError."""
    def __eq__(self, other: object) -> bool: ...

@final
class RunResult:
    """One finished run: every signal as a read-only numpy array, summary and metrics."""

    @property
    def variant(self) -> str:
        """Variant name."""
    @property
    def summary(self) -> dict[str, Any]:
        """The run's summary as in ``eft run --summary`` JSON."""
    @property
    def metrics(self) -> dict[str, Any]:
        """The metrics by name, worst over actuators."""
    @property
    def config(self) -> Config:
        """The configuration of the run."""
    @property
    def record(self) -> Record:
        """The record of the run."""
    @property
    def dt(self) -> float:
        """Sample interval of the signals (s)."""
    @property
    def time(self) -> _F64:
        """Time of each sample (s)."""
    @property
    def ground_accel(self) -> _F64:
        """Ground acceleration at each sample (m/s^2)."""
    @property
    def tripped(self) -> npt.NDArray[np.bool_]:
        """Whether the interlock had tripped at each sample."""
    @property
    def actuators(self) -> list[dict[str, _F64]]:
        """Per actuator, a dict of its signals."""
    @property
    def masses(self) -> list[dict[str, _F64]]:
        """Per mass, a dict of its signals."""
    def to_mcap(
        self,
        path: _Path,
        *,
        decimate: int = 1,
        overwrite: bool = False,
        precision: str = "f32",
        compression: str = "lz4",
    ) -> dict[str, Any]:
        """Write this run to an MCAP file (precision "f32"/"f64", compression "lz4"/"none", or "zstd" in a wheel built with the zstd feature)."""
    def columns(self) -> dict[str, npt.NDArray[Any]]:
        """Every signal as a table column: ground_accel, tripped, force_0, ..., x_0, ..."""
    def to_pandas(self) -> Any:
        """The signals as a pandas.DataFrame indexed by time (s)."""
    def to_polars(self) -> Any:
        """The signals as a polars.DataFrame, time (s) first."""
    def _repr_html_(self) -> str: ...
    def __getitem__(self, name: str) -> npt.NDArray[Any]: ...

@final
class StepResult:
    """What one controller period observed and applied, at its start. Per-actuator values
    are a float for one mass and a tuple of N floats (actuator 0 first) for N masses."""

    @property
    def time(self) -> float:
        """Time of the sample (s)."""
    @property
    def force_cmd(self) -> _PerActuator:
        """Command force (N)."""
    @property
    def command_volts(self) -> _PerActuator:
        """Command volts (V)."""
    @property
    def correction_volts(self) -> _PerActuator:
        """Correction volts (V)."""
    @property
    def feedback_volts(self) -> _PerActuator:
        """Feedback volts (V)."""
    @property
    def drive_volts(self) -> _PerActuator:
        """Error volts applied to the valve (V)."""
    @property
    def spool(self) -> _PerActuator:
        """Spool opening."""
    @property
    def flow(self) -> _PerActuator:
        """Flow into the actuator (m^3/s)."""
    @property
    def pressure(self) -> _PerActuator:
        """Load pressure (Pa)."""
    @property
    def force(self) -> _PerActuator:
        """Actuator force (N)."""
    @property
    def x(self) -> _PerActuator:
        """Displacement (m)."""
    @property
    def v(self) -> _PerActuator:
        """Velocity (m/s)."""
    @property
    def a(self) -> _PerActuator:
        """Acceleration (m/s^2)."""
    @property
    def tripped(self) -> bool:
        """Whether an interlock has tripped."""
    def as_dict(self) -> dict[str, Any]:
        """The values as a dict keyed by STEP_FIELDS."""

@final
class ControllerOutput:
    """The controller's volts for one evaluation."""

    @property
    def command_volts(self) -> float:
        """Command volts Vc."""
    @property
    def correction_volts(self) -> float:
        """Correction volts Vvfc."""
    @property
    def feedback_volts(self) -> float:
        """Feedback volts Vf."""
    @property
    def drive_volts(self) -> float:
        """Servovalve command Ve = Vc + Vvfc - Vf."""

@final
class Controller:
    """The force controller with the velocity feedback correction alone."""

    def __new__(cls, config: Config, actuator: int = 0) -> Self:
        """The controller of actuator ``actuator`` of ``config``."""
    def update(
        self,
        force_cmd: float,
        force: float,
        velocity: float,
        *,
        force_cmd_rate: float = 0.0,
        expected_velocity: float = 0.0,
        expected_acceleration: float = 0.0,
        displacement: float = 0.0,
        acceleration: float = 0.0,
        window_force_cmd: tuple[float, float] | None = None,
        window_expected_velocity: float | None = None,
    ) -> ControllerOutput:
        """The whole controller at one sample: command, correction and force loop."""
    def reference(
        self,
        force_cmd: float,
        force: float,
        velocity: float,
        *,
        force_cmd_rate: float = 0.0,
        expected_velocity: float = 0.0,
        expected_acceleration: float = 0.0,
        displacement: float = 0.0,
        acceleration: float = 0.0,
        window_force_cmd: tuple[float, float] | None = None,
        window_expected_velocity: float | None = None,
    ) -> tuple[float, float]:
        """Command and correction volts (Vc, Vvfc)."""
    def update_many(
        self,
        force_cmd: npt.ArrayLike,
        force: npt.ArrayLike,
        velocity: npt.ArrayLike,
        *,
        force_cmd_rate: Optional[npt.ArrayLike] = None,
        expected_velocity: Optional[npt.ArrayLike] = None,
        expected_acceleration: Optional[npt.ArrayLike] = None,
        displacement: Optional[npt.ArrayLike] = None,
        acceleration: Optional[npt.ArrayLike] = None,
        window_force_cmd: Optional[npt.ArrayLike] = None,
        window_expected_velocity: Optional[npt.ArrayLike] = None,
    ) -> dict[str, _F64]:
        """``update`` over arrays, sample after sample."""
    @property
    def window(self) -> tuple[float, float]:
        """Offsets (s1, s2) after a sample over which its output acts."""
    def reset(self) -> None:
        """Forget the predictor's history."""
    def force_loop(self, reference: float, force: float) -> float:
        """Ve = reference - CF force."""
    @property
    def loop_pole(self) -> float:
        """The assumed force-loop pole a (1/s)."""
    @property
    def params(self) -> dict[str, Any]:
        """The controller's parameters."""

@final
class Stepper:
    """The closed loop advanced one controller period per ``step``."""

    def __new__(cls, config: Config, record: Optional[Record] = None) -> Self:
        """A stepping loop at rest at t = 0 for ``config``, driven by ``record`` if given."""
    def step(self, ag: Optional[_Ground] = None, next_ag: Optional[_Ground] = None) -> StepResult:
        """One controller period (``ag`` only without a record)."""
    def step_many(
        self,
        ag: Optional[npt.ArrayLike] = None,
        out: Optional[dict[str, Any]] = None,
        next_ag: Optional[_Ground] = None,
        *,
        periods: Optional[int] = None,
    ) -> dict[str, npt.NDArray[Any]]:
        """Many steps with the GIL released, filling preallocated arrays."""
    @property
    def masses(self) -> int:
        """Number of masses (and actuators) N."""
    @property
    def record_periods(self) -> Optional[int]:
        """With a record, the periods ``run`` simulates on it; else None."""
    @property
    def period(self) -> float:
        """The controller period (s)."""
    @property
    def time(self) -> float:
        """The current time (s)."""
    @property
    def steps(self) -> int:
        """Controller periods taken so far."""
    @property
    def uses_propagator(self) -> bool:
        """Whether the precomputed propagator advances the plant."""
    @property
    def fastest_eigenvalue(self) -> float:
        """The fastest eigenvalue magnitude (1/s) of the stability check."""
    @property
    def trip(self) -> Optional[dict[str, Any]]:
        """The interlock trip, or None."""
    def controller(self, actuator: int = 0) -> Controller:
        """The controller of one actuator of the loop alone."""

def presets() -> list[tuple[str, str, str]]:
    """The built-in presets as (section, name, description)."""

def default_config_toml() -> str:
    """The full default configuration as documented TOML."""

def config_docs() -> dict[str, str]:
    """One line of documentation per configuration key."""

def comparison_set(config: Optional[Config] = None) -> list[tuple[str, Config]]:
    """The comparison set of ``config`` as (name, Config)."""

def run(
    record: Record,
    config: Optional[Config] = None,
    *,
    variant: str = "run",
    raise_on_trip: bool = False,
) -> RunResult:
    """Run ``config`` on ``record`` with the GIL released."""

def run_all(
    record: Record, variants: Optional[Iterable[tuple[str, Config]]] = None
) -> list[RunResult]:
    """Run several named configurations on ``record`` in parallel."""

def compare(record: Record, config: Optional[Config] = None) -> list[RunResult]:
    """The comparison set of ``config`` on ``record``, as ``eft run``."""

def summary(record: Record, results: Sequence[RunResult]) -> dict[str, Any]:
    """The ``eft run --summary`` JSON of ``results`` as a dict."""

def table(record: Record, results: Sequence[RunResult]) -> str:
    """The table ``eft run`` prints."""

def read_mcap(path: _Path) -> list[RunResult]:
    """Read back an MCAP file eft wrote: one RunResult per run."""

def analyze(
    config: Optional[Config] = None,
    *,
    fmin: float = 0.1,
    fmax: Optional[float] = None,
    points: int = 400,
    hold_delay: bool = False,
) -> dict[str, Any]:
    """The linear analysis ``eft analyze`` prints: poles, zeros, RK4 limits, Bode data."""

def linear_model(config: Optional[Config] = None) -> dict[str, Any]:
    """The linearised loop as state-space matrices."""

def write_mcap(
    path: _Path,
    results: Sequence[RunResult],
    *,
    decimate: int = 1,
    overwrite: bool = False,
    precision: str = "f32",
    compression: str = "lz4",
) -> dict[str, Any]:
    """Write several runs of one record to one MCAP file."""

def envelope(
    record: Record,
    config: Optional[Config] = None,
    *,
    valves: Optional[Iterable[Union[str, Config]]] = None,
    alpha: float = 0.8,
    configured: bool = False,
) -> dict[str, Any]:
    """The servovalve sizing of the paper's Fig. 5, as ``eft envelope``."""

def batch(
    records: Union[Record, Iterable[Record]],
    sweep: dict[str, list[Any]],
    config: Optional[Config] = None,
    *,
    threads: int = 0,
) -> dict[str, npt.NDArray[Any]]:
    """A sweep run in parallel in Rust; a dict of numpy columns."""

def sdof_response(
    accel: npt.NDArray[np.float64],
    dt: float,
    mass: float,
    stiffness: float,
    damping: float,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Exact relative x, v of a linear SDOF under base acceleration, from rest."""
