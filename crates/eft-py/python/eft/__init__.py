"""eft: effective force testing, simulated, from Python.

The same Rust code as the ``eft`` command (crates eft-core and eft-lab): read records,
build and edit configurations, run the closed loop with the GIL released and get every
signal as a numpy array, run the comparison set, the servovalve envelope and sweeps, and
step the loop (or the controller alone) one controller period at a time.

>>> import eft
>>> rec = eft.Record.read("records/elcentro.csv")            # doctest: +SKIP
>>> res = eft.run(rec, eft.Config())                         # doctest: +SKIP
>>> res.metrics["force_normalised_error_pct"]                # doctest: +SKIP
>>> res.to_pandas()                                          # doctest: +SKIP
"""

import collections.abc as _abc
import typing as _typing

import numpy as _np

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
    analyze,
    batch,
    compare,
    comparison_set,
    config_docs,
    default_config_toml,
    envelope,
    linear_model,
    presets,
    read_mcap,
    run,
    run_all,
    sdof_response,
    summary,
    write_mcap,
)
from eft._eft import table as _table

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
    "Table",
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
    "state_space",
    "summary",
    "table",
    "write_mcap",
]

# A Config is a mapping of dotted keys to values, with every mixin method a caller uses
# (keys, items, values, get, update, `in`, iteration) implemented in Rust.
_abc.MutableMapping.register(Config)


class Table(str):
    """The table ``eft run`` prints (a ``str``), shown in Jupyter as an HTML table of
    each run's metrics."""

    _rows: "list[tuple[str, dict[str, _typing.Any]]]"

    def __new__(cls, text: str, rows: "list[tuple[str, dict[str, _typing.Any]]]") -> "Table":
        t = super().__new__(cls, text)
        t._rows = rows
        return t

    def _repr_html_(self) -> str:
        import html

        if not self._rows:
            return "<table></table>"
        names = list(self._rows[0][1])
        head = "".join(f"<th>{html.escape(n)}</th>" for n in ["variant", *names])

        def cell(v: _typing.Any) -> str:
            if isinstance(v, float):
                return "&ndash;" if v != v else f"{v:.4f}"
            return "&ndash;" if v is None else html.escape(str(v))

        body = "".join(
            "<tr>"
            + f"<td>{html.escape(variant)}</td>"
            + "".join(f'<td style="text-align:right">{cell(m[n])}</td>' for n in names)
            + "</tr>"
            for variant, m in self._rows
        )
        return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def table(record: Record, results: "_typing.Sequence[RunResult]") -> Table:
    """The at-a-glance table ``eft run`` prints for ``results`` on ``record``: a ``str``
    that Jupyter shows as an HTML table of each run's metrics."""
    return Table(_table(record, results), [(r.variant, r.metrics) for r in results])


def state_space(config: _typing.Optional[Config] = None) -> _typing.Any:
    """The linearised analog loop of ``config`` as a ``control.StateSpace`` (needs
    python-control): states x (N, m), v (N, m/s), p (N, Pa); inputs the command fields
    ``force_i`` (N), ``force_rate_i`` (N/s), ``velocity_i`` (m/s) and ``acceleration_i``
    (m/s^2) per actuator, as the controller reads them; outputs the actuator forces
    ``F_i = A_i p_i`` (N) and the displacements ``x_i`` (m). The matrices are
    ``linear_model(config)``'s, so its poles are ``analyze(config)``'s.

    Only the analog loop is a continuous-time system: a digital or mixed controller
    holds its output over a period, and ``analyze`` gives that loop's poles and exact
    sampled-data response. Raises ``ValueError`` for those timings."""
    try:
        import control  # type: ignore[import-untyped]
    except ImportError as e:  # pragma: no cover - the message is the point
        raise ImportError("eft.state_space needs python-control: pip install control") from e
    m = linear_model(config)
    if m["timing"] != "analog":
        raise ValueError(
            f"controller.timing = {m['timing']!r}: only the analog loop is a continuous "
            "state space; use eft.analyze for the sampled loop's poles and response"
        )
    n = m["masses"]
    kinds = ["force", "force_rate", "velocity", "acceleration"]
    b = _np.hstack([m["b_cmd"][k] for k in kinds])
    c = _np.zeros((2 * n, 3 * n))
    for i in range(n):
        c[i, 2 * n + i] = m["areas"][i]
        c[n + i, i] = 1.0
    d = _np.zeros((2 * n, 4 * n))
    inputs = [f"{k}_{i}" for k in kinds for i in range(n)]
    outputs = [f"F_{i}" for i in range(n)] + [f"x_{i}" for i in range(n)]
    states = [f"{s}_{i}" for s in ("x", "v", "p") for i in range(n)]
    return control.ss(m["a"], b, c, d, inputs=inputs, outputs=outputs, states=states)
