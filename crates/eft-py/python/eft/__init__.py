"""eft: effective force testing, simulated, from Python.

The same Rust code as the ``eft`` command (crates eft-core and eft-lab): read records,
build and edit configurations, run the closed loop with the GIL released and get every
signal as a numpy array, run the comparison set, the servovalve envelope and sweeps, and
step the loop (or the controller alone) one controller period at a time.

>>> import eft
>>> rec = eft.Record.read("records/elcentro.csv")            # doctest: +SKIP
>>> res = eft.run(rec, eft.Config())                         # doctest: +SKIP
>>> res.metrics["force_normalised_error_pct"]                # doctest: +SKIP
"""

import collections.abc as _abc

from eft._eft import (
    STEP_FIELDS,
    SUPPORTED_MASSES,
    Config,
    ConfigError,
    Controller,
    ControllerOutput,
    EftError,
    EftFileNotFoundError,
    EftIOError,
    InterlockError,
    InternalError,
    NumericalError,
    OutputExistsError,
    Record,
    RecordError,
    RunResult,
    Stepper,
    StepResult,
    UnknownKeyError,
    __version__,
    batch,
    compare,
    comparison_set,
    config_docs,
    default_config_toml,
    envelope,
    presets,
    run,
    run_all,
    sdof_response,
    summary,
    table,
    write_mcap,
)

__all__ = [
    "STEP_FIELDS",
    "SUPPORTED_MASSES",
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
    "StepResult",
    "Stepper",
    "UnknownKeyError",
    "__version__",
    "batch",
    "compare",
    "comparison_set",
    "config_docs",
    "default_config_toml",
    "envelope",
    "presets",
    "run",
    "run_all",
    "sdof_response",
    "summary",
    "table",
    "write_mcap",
]

# A Config is a mapping of dotted keys to values, with every mixin method a caller uses
# (keys, items, values, get, update, `in`, iteration) implemented in Rust.
_abc.MutableMapping.register(Config)
