"""Parameter sweeps: many runs of one base config, serially or on Dask distributed.

:func:`sweep` (re-exported as ``heapflow.sweep``) is the Python front door and
:func:`run_sweep_file` is what ``heapflow sweep SWEEP.toml`` does. A sweep writes
into its output folder::

    runs/<hash>.json     one record per finished run (written atomically)
    fields/<hash>.nc     r and h of each run, if keep_fields
    results.parquet      the tidy table, one row per run (results.csv on request)
    results.nc           for a Cartesian sweep: one dimension per varied field
    sweep.toml           the sweep file, as given (heapflow sweep only)

Runs are keyed by the hash of their resolved config: running the same sweep again
computes only what is missing, which makes an interrupted sweep resumable.

Modules: :mod:`.spec` (the sweep file, validated before anything runs),
:mod:`.metrics` (the named metrics), :mod:`.execute` (one run, serial and Dask
loops), :mod:`.results` (table and Dataset). pandas, xarray and dask are imported
inside functions only, so ``import heapflow`` stays light.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .metrics import METRICS, Metric, MetricSpec
from .spec import Run, SweepError, SweepSpec, load_sweep, make_spec

__all__ = [
    "METRICS",
    "Metric",
    "MetricSpec",
    "Run",
    "SweepError",
    "SweepResult",
    "SweepSpec",
    "load_sweep",
    "make_spec",
    "run_spec",
    "run_sweep_file",
    "sweep",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepResult:
    """What a sweep gives back.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per run (see :mod:`heapflow.sweeps.results` for the columns).
    dataset : xarray.Dataset or None
        For a Cartesian sweep, the metrics with one dimension per varied field.
    out : Path or None
        The output folder (None when the sweep ran in a temporary one).
    computed, reused, failed, missing : int
        Runs computed now, taken from earlier records, recorded as failed (now or
        before), and not computed at all.
    files : tuple of Path
        The result files written.
    """

    table: Any
    dataset: Any
    out: Path | None
    computed: int
    reused: int
    failed: int
    missing: int
    files: tuple[Path, ...] = ()

    @property
    def complete(self) -> bool:
        """True when every run has a record (ok or failed)."""
        return self.missing == 0

    def summary(self) -> str:
        """One line: counts and where the table is."""
        n = len(self.table)
        text = (
            f"{n} runs: {self.computed} computed, {self.reused} reused, "
            f"{self.failed} failed, {self.missing} missing"
        )
        if self.out is not None:
            text += f"; results in {self.out / 'results.parquet'}"
        return text

    def fields(self, run: int):
        """The kept :class:`~heapflow.Solution` of row ``run`` (keep_fields only)."""
        from ..io import load

        if self.out is None:
            raise ValueError("the sweep ran without an output folder; no fields kept")
        path = self.out / "fields" / f"{self.table['hash'].iloc[run]}.nc"
        if not path.exists():
            raise ValueError(f"no fields for run {run}: {path} does not exist")
        return load(path)


def _check_libraries() -> None:
    from importlib.util import find_spec

    missing = [m for m in ("pandas", "pyarrow") if find_spec(m) is None]
    if missing:
        raise SweepError(
            f"a sweep needs {' and '.join(missing)}: pip install 'heapflow[sweep]'"
        )


def _check_out(out: Any) -> Path:
    """The output folder, checked for use; nothing is left behind by the check.

    An existing folder is fine (its finished runs are reused); otherwise its parent
    must exist. ``os.access`` is not enough: it says yes to root everywhere, /proc
    included, and knows nothing of read-only mounts. So a folder is made and
    removed where the sweep will write, and the OS's refusal is the error.
    """
    if not isinstance(out, str | os.PathLike):
        raise SweepError(f"--out {out!r}: a folder path (str or Path) is required")
    if not str(os.fspath(out)).strip():
        # Path("") is ".": the files would land in the working directory.
        raise SweepError(f"--out {str(out)!r}: an empty path; give a folder name")
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise SweepError(f"--out {str(out)!r} exists and is not a directory")
    where = path if path.is_dir() else path.absolute().parent
    if not where.is_dir():
        raise SweepError(f"--out {str(out)!r}: the parent {str(where)!r} is missing")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".heapflow-check-", dir=where))
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise SweepError(
            f"--out {str(out)!r}: cannot create a folder in {str(where)!r} ({reason})"
        ) from None
    return path


def _prepare(folder: Path, keep_fields: bool, sweep_text: str | None) -> None:
    """Create the output folder's layout; a refusal of the OS is a one-line
    SweepError, and a folder made here is removed again then."""
    from .execute import _atomic_write_text

    made = not folder.exists()
    try:
        (folder / "runs").mkdir(parents=True, exist_ok=True)
        if keep_fields:
            (folder / "fields").mkdir(exist_ok=True)
        if sweep_text is not None:
            _atomic_write_text(folder / "sweep.toml", sweep_text)
    except OSError as exc:
        if made:
            shutil.rmtree(folder, ignore_errors=True)
        reason = exc.strerror or type(exc).__name__
        where = exc.filename or folder
        raise SweepError(
            f"--out {str(folder)!r}: cannot write {str(where)!r} ({reason})"
        ) from None


def _done(
    rec: Mapping[str, Any] | None,
    spec: SweepSpec,
    out: Path,
    run: Run,
    retry_failed: bool,
) -> bool:
    if rec is None or rec.get("metrics_key") != spec.metrics_key:
        return False
    if rec.get("status") == "failed":
        return not retry_failed
    if rec.get("status") != "ok":
        return False
    return not spec.keep_fields or (out / "fields" / f"{run.hash}.nc").exists()


def run_spec(
    spec: SweepSpec,
    out: str | Path | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    csv: bool = False,
    progress: bool = True,
    retry_failed: bool = False,
    on_result: Callable[[Run, Mapping[str, Any]], None] | None = None,
    sweep_text: str | None = None,
) -> SweepResult:
    """Run a validated sweep (see :func:`sweep` for the parameters).

    Raises
    ------
    SweepError
        Before anything runs: an output folder that cannot be created (or an
        empty name), a malformed or unreachable scheduler, missing libraries.
    KeyboardInterrupt
        After Ctrl-C, once the pending work is cancelled and the results of the
        finished runs are written.
    """
    from tqdm import tqdm

    from . import execute, results

    _check_libraries()
    if spec.keep_fields and out is None:
        raise SweepError("keep_fields = true needs an output folder (out=...)")
    if out is not None:
        folder = _check_out(out)
        temporary = False
    else:
        folder = Path(tempfile.mkdtemp(prefix="heapflow-sweep-"))
        temporary = True
    note = execute.stderr_note if progress else (lambda text: None)
    try:
        old = execute.read_records(folder)
        records = {
            r.hash: old[r.hash]
            for r in spec.runs_resolved
            if _done(old.get(r.hash), spec, folder, r, retry_failed)
        }
        todo = [r for r in spec.runs_resolved if r.hash not in records]
        reused = len(records)
        executor = (
            execute.open_executor(scheduler, workers, on_note=note) if todo else None
        )
        computed = failed_now = 0
        interrupted = False
        try:
            _prepare(folder, spec.keep_fields, sweep_text)
            if executor is not None:
                where = executor.description
                note(
                    f"{len(spec)} runs, {reused} already done, {len(todo)} to "
                    f"compute {where}"
                )
                if executor.dashboard:
                    note(f"Dask dashboard: {executor.dashboard}")
                bar = tqdm(
                    total=len(todo),
                    desc="heapflow sweep",
                    unit="run",
                    file=sys.stderr,
                    disable=not progress,
                    dynamic_ncols=True,
                )
                lost: dict[str, str] = {}
                try:
                    stream = executor.results(todo, spec.metrics, spec.keep_fields)
                    for run, record, fields, error in stream:
                        if error is not None:
                            lost[run.hash] = error
                        else:
                            full = {**record, "metrics_key": spec.metrics_key}
                            execute.write_record(folder, run, full, fields)
                            records[run.hash] = {"hash": run.hash, **full}
                            computed += 1
                            failed_now += record["status"] == "failed"
                            if on_result is not None:
                                on_result(run, records[run.hash])
                        bar.set_postfix(
                            failed=failed_now,
                            lost=len(lost),
                            left=len(todo) - computed - len(lost),
                            refresh=False,
                        )
                        bar.update()
                except KeyboardInterrupt:
                    interrupted = True
                    executor.cancel()
                finally:
                    bar.close()
                for key, error in lost.items():
                    records[key] = {"status": "missing", "error": error}
        finally:
            if executor is not None:
                executor.close()
        table = results.to_table(spec, records)
        files = tuple(results.write_results(folder, spec, table, csv=csv))
        dataset = None
        if spec.cartesian:
            dataset = results.to_dataset(spec, table)
        counts = table["status"].value_counts()
        result = SweepResult(
            table=table,
            dataset=dataset,
            out=None if temporary else folder,
            computed=computed,
            reused=reused,
            failed=int(counts.get("failed", 0)),
            missing=int(counts.get("missing", 0)),
            files=() if temporary else files,
        )
    finally:
        if temporary:
            shutil.rmtree(folder, ignore_errors=True)
    if interrupted:
        execute.stderr_note(
            f"interrupted: {computed} runs computed now, {result.missing} missing; "
            "run the same sweep again to resume"
        )
        raise KeyboardInterrupt
    return result


def sweep(
    base: Any,
    vary: Mapping[str, Sequence[Any]] | None = None,
    metrics: Sequence[Any] = ("layer_period",),
    *,
    runs: Sequence[Mapping[str, Any]] = (),
    mode: str = "product",
    keep_fields: bool = False,
    out: str | Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    csv: bool = False,
    progress: bool = False,
    retry_failed: bool = False,
    on_result: Callable[[Run, Mapping[str, Any]], None] | None = None,
) -> SweepResult:
    """Run a parameter sweep: every combination of values, one row of metrics each.

    Parameters
    ----------
    base : Problem, Config, mapping or path
        The base run: a :class:`~heapflow.Problem` (with the default solver and
        output: grid method, t_end = 2 [T]), a :class:`heapflow.config.Config`, a
        parsed config document, or a TOML file (a ``[sweep]`` table in it is
        ignored).
    vary : mapping of str to list
        Dotted config paths and their values, e.g. ``{"material.v_u": [0.5, 1.0],
        "inflow.r0": [0.05, 0.1]}``.
    metrics : sequence
        Metric names from :data:`METRICS` (``"layer_period"``, ``"front"``,
        ``"front_at"``, ``"wall_height"``, ``"slope_exponent"``, ``"mass_defect"``,
        ``"event_time"``, ``"n_events"``, ``"cpu_time"``, ...), with options as
        ``{"name": "front_at", "times": [1.0, 2.0]}``, or callables
        ``f(solution) -> float`` named by their ``__name__``.
    runs : sequence of mappings, optional
        Explicit runs (path -> value), each crossed with ``vary``.
    mode : {"product", "zip"}
        Cartesian product of the ``vary`` lists, or the lists side by side.
    keep_fields : bool
        Keep r and h of every run as ``fields/<hash>.nc`` (needs ``out``).
    out : str or Path, optional
        Output folder; finished runs there are reused. Default: a temporary folder,
        deleted afterwards (nothing is resumable then).
    scheduler : str, optional
        Address of a running Dask scheduler, ``tcp://host:port`` (or ``tls://``,
        ``ws://``, ``wss://``, ``ucx://``, ``inproc://``).
    workers : int, optional
        Worker processes of the local Dask cluster (default: the cores of this
        machine); 1 runs serially in this process, with identical results.
    csv : bool
        Also write ``results.csv``.
    progress : bool
        Progress bar and notes on stderr.
    retry_failed : bool
        Recompute runs recorded as failed (they are reused by default).
    on_result : callable, optional
        ``on_result(run, record)`` after each run is recorded.

    Returns
    -------
    SweepResult

    Raises
    ------
    SweepError
        A ``ValueError``: a bad sweep (an argument of the wrong type, unknown field,
        empty list, wrong type, NaN, invalid resolved config or problem, unknown
        metric or option out of range), an output folder that cannot be created,
        or a malformed or unreachable scheduler; raised before anything runs.

    Examples
    --------
    >>> import heapflow as hf
    >>> res = hf.sweep(hf.Problem(), {"inflow.r0": [0.05, 0.1], "solver.method":
    ...     ["exact"]}, ["layer_period"], workers=1)  # doctest: +SKIP
    >>> res.table[["inflow.r0", "layer_period"]]  # doctest: +SKIP
    """
    spec = make_spec(base, vary, metrics, runs=runs, mode=mode, keep_fields=keep_fields)
    return run_spec(
        spec,
        out,
        scheduler=scheduler,
        workers=workers,
        csv=csv,
        progress=progress,
        retry_failed=retry_failed,
        on_result=on_result,
    )


def run_sweep_file(
    path: str | Path,
    *,
    out: str | Path | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    csv: bool = False,
    progress: bool = True,
    retry_failed: bool = False,
) -> SweepResult:
    """``heapflow sweep``: validate a sweep file, run it, write its results.

    Parameters
    ----------
    path : str or Path
        The sweep file (a run config plus a ``[sweep]`` table).
    out : str or Path, optional
        Output folder; default ``<file stem>-sweep``.

    Other parameters are those of :func:`sweep`.
    """
    path = Path(path)
    spec = load_sweep(path)
    text = path.read_text(encoding="utf-8")
    # Not Path(out): Path("") is "." and would hide an empty --out from run_spec.
    folder = out if out is not None else f"{path.stem}-sweep"
    return run_spec(
        spec,
        folder,
        scheduler=scheduler,
        workers=workers,
        csv=csv,
        progress=progress,
        retry_failed=retry_failed,
        sweep_text=text,
    )
