"""The sweep file: an xarray Dataset on the grid, kept as one netCDF-3 file, rewritten atomically.

Layout (``xr.load_dataset(path)``)::

    dimensions      one per axis, in the spec's order, with the axis values as coordinates
    <observable>    float64 on the grid; NaN = pending, undefined (e.g. no efficiency), or
                    not measured because the run stopped early
    status          str: pending | completed | failed (solver failure) | error (Python exception)
    message         str: why a point failed or errored; '' otherwise
    finished_at     str: when the point finished (UTC, ISO 8601); '' while pending
    attrs           format, name, source, description, solver, protocol, scene (TOML of the scene
                    with the fixed overrides), fixed, axes, observables (JSON), fem_rod_version

Why one netCDF file rewritten whole: a sweep's results are small (the 40 × 40
map is about 0.5 MB), so writing all of it takes about 0.1 s; the file goes to
a temporary name beside the target, is flushed to disk and renamed over it, and
a rename is atomic. Whatever stops the writer (Ctrl-C, ``kill -9``, a full disk),
the file under the final name is a complete earlier or later version, never a
torn one, and anyone can open it while the sweep runs. The format is
self-describing and read by xarray, netCDF4, ncdump and ParaView alike. It is
written as classic netCDF-3 through scipy: the netCDF-4/HDF5 engines bring an
HDF5 library that clashes with the one DOLFINx loads into the same process.

A file resumes only the sweep that made it: the scene, solver, protocol, fixed
overrides, axes and observables must match, or :class:`SweepFileError` says
what differs.
"""
from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np
import xarray as xr

from fem_rod import __version__
from fem_rod.io.files import FileBusyError, InputFileError, atomic_write, decode_file
from fem_rod.io.files import exclusive as files_exclusive
from fem_rod.io.results import ResultFileError
from fem_rod.scene.text import scene_difference, scene_to_toml
from fem_rod.studies.point import STATUSES, PointOutcome
from fem_rod.studies.sweep_spec import SweepSpec

FORMAT = "fem_rod-sweep-1"
# netCDF-3 through scipy: no HDF5 library, which would clash with the one DOLFINx loads.
ENGINE = "scipy"
TEXT_VARIABLES = ("status", "message", "finished_at")


class SweepFileError(ResultFileError):
    """A sweep file that is unreadable, of another format, or made by a different sweep."""


class SweepWriteError(RuntimeError):
    """The sweep file could not be written at the end (disk full, permissions); the message says where
    the results went instead."""


class SweepStore:
    """The results of one sweep in memory, saved to ``path`` on :meth:`save`."""

    def __init__(self, spec: SweepSpec, path: Path, arrays: dict[str, np.ndarray]):
        self.spec, self.path, self.arrays = spec, path, arrays
        self.saved_once = False   # the sweep's own first save succeeded (see fem_rod.studies.sweep._save)
        self.warned = False

    @classmethod
    def open(cls, spec: SweepSpec, path: str | Path, overwrite: bool = False) -> "SweepStore":
        """The store of ``path``: its saved results if the file exists (and matches), else all pending."""
        path = Path(path)
        if path.exists() and not overwrite:
            return cls(spec, path, _arrays_from_file(spec, path))
        return cls(spec, path, _empty_arrays(spec))

    def pending(self, retry_failed: bool = False) -> list[int]:
        """Flat indices still to compute (also the failed and errored ones with ``retry_failed``)."""
        status = self.arrays["status"].ravel()
        redo = ("pending", "failed", "error") if retry_failed else ("pending",)
        return [int(i) for i in np.flatnonzero(np.isin(status, redo))]

    def record(self, flat: int, outcome: PointOutcome) -> None:
        index = self.spec.index(flat)
        for name in self.spec.observables:
            self.arrays[name][index] = outcome.values.get(name, np.nan)
        self.arrays["status"][index] = outcome.status
        self.arrays["message"][index] = outcome.message
        self.arrays["finished_at"][index] = outcome.finished_at

    def counts(self) -> dict[str, int]:
        status = self.arrays["status"]
        return {name: int(np.count_nonzero(status == name)) for name in STATUSES}

    def problems(self) -> list[tuple[str, str, str]]:
        """(point label, status, message) of every failed or errored point."""
        status = self.arrays["status"].ravel()
        message = self.arrays["message"].ravel()
        return [(self.spec.label(int(i)), str(status[i]), str(message[i]))
                for i in np.flatnonzero(np.isin(status, ("failed", "error")))]

    def dataset(self) -> xr.Dataset:
        spec = self.spec
        dims = [axis.name for axis in spec.axes]
        coords = {axis.name: _coordinate(axis.values) for axis in spec.axes}
        variables = {name: (dims, values) for name, values in self.arrays.items()}
        return xr.Dataset(variables, coords=coords, attrs=_attributes(spec))

    def save(self, path: str | Path | None = None) -> Path:
        """Write the whole dataset to a temporary file, flush it, rename it over ``path`` (default: the
        store's; atomic; through a symlink, the file it points to is replaced and the link stays)."""
        target = self.path if path is None else Path(path)
        atomic_write(target, lambda tmp: self.dataset().to_netcdf(tmp, engine=ENGINE))
        return target


@contextmanager
def exclusive(path: str | Path) -> Iterator[None]:
    """Hold a lock beside ``path`` so that two sweeps never write one file (:func:`fem_rod.io.files.exclusive`)."""
    try:
        with files_exclusive(path, "sweep"):
            yield
    except FileBusyError as exc:
        raise SweepFileError(str(exc)) from None


def read_sweep(path: str | Path) -> xr.Dataset:
    """Load a sweep file into memory (the file is closed again), checking its format."""
    path = Path(path)
    try:
        ds = decode_file(path, "sweep file", lambda p: xr.load_dataset(p, engine=ENGINE))
    except InputFileError as exc:
        raise SweepFileError(path, exc.reason) from None
    if ds.attrs.get("format") != FORMAT or "status" not in ds:
        raise SweepFileError(f"{path}: not a fem_rod sweep file (format {ds.attrs.get('format')!r})")
    return ds


def _empty_arrays(spec: SweepSpec) -> dict[str, np.ndarray]:
    arrays = {name: np.full(spec.shape, np.nan) for name in spec.observables}
    arrays["status"] = np.full(spec.shape, "pending", dtype=object)
    arrays["message"] = np.full(spec.shape, "", dtype=object)
    arrays["finished_at"] = np.full(spec.shape, "", dtype=object)
    return arrays


def _arrays_from_file(spec: SweepSpec, path: Path) -> dict[str, np.ndarray]:
    ds = read_sweep(path)
    try:
        return _arrays_of(spec, path, ds)
    except SweepFileError:
        raise
    except (KeyError, ValueError, TypeError) as exc:   # variables missing or of the wrong kind
        raise SweepFileError(path, f"damaged sweep file ({type(exc).__name__}: {exc}); use another output or "
                                   "--overwrite to start it again") from None


def _arrays_of(spec: SweepSpec, path: Path, ds: xr.Dataset) -> dict[str, np.ndarray]:
    differences = _differences(spec, ds)
    if differences:
        raise SweepFileError(f"{path} holds a different sweep ({'; '.join(differences)}); use another output "
                             f"or --overwrite to start it again")
    # Strings come back as fixed-width numpy strings; object arrays take messages of any length.
    arrays = {name: ds[name].values.astype(float) for name in spec.observables}
    arrays.update({name: ds[name].values.astype(object) for name in TEXT_VARIABLES})
    unknown = set(arrays["status"].ravel()) - set(STATUSES)
    if unknown:
        raise SweepFileError(f"{path}: unknown status values {sorted(unknown)}; allowed: {', '.join(STATUSES)}")
    return arrays


def _attributes(spec: SweepSpec) -> dict[str, str]:
    return {
        "format": FORMAT,
        "name": spec.name,
        "description": spec.description,
        "source": spec.source,
        "solver": spec.solver,
        "protocol": spec.protocol,
        "scene": scene_to_toml(spec.base_scene),
        "fixed": json.dumps(spec.fixed, sort_keys=True),
        "axes": json.dumps({axis.name: axis.scale for axis in spec.axes}),
        "observables": json.dumps(list(spec.observables)),
        "continuation": spec.continuation or "",
        "fem_rod_version": __version__,
    }


def _differences(spec: SweepSpec, ds: xr.Dataset) -> list[str]:
    """What makes ``ds`` another sweep than ``spec`` (empty when it is the same one)."""
    expected = _attributes(spec)
    found = []
    for key in ("solver", "protocol", "fixed", "observables", "continuation"):
        if ds.attrs.get(key, "") != expected[key]:
            found.append(f"{key}: file {ds.attrs.get(key)!r}, spec {expected[key]!r}")
    scene_change = scene_difference(ds.attrs.get("scene", ""), expected["scene"])
    if scene_change:
        found.append("scene: " + scene_change)
    dims = [axis.name for axis in spec.axes]
    if list(ds["status"].dims) != dims:
        found.append(f"axes: file {list(ds['status'].dims)}, spec {dims}")
    else:
        for axis in spec.axes:
            if not np.array_equal(ds[axis.name].values, _coordinate(axis.values)):
                found.append(f"axes.{axis.name}: the values differ")
    return found


def _coordinate(values: tuple) -> np.ndarray:
    return np.array(values, dtype=object) if isinstance(values[0], str) else np.array(values)
