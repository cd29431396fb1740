"""Result archives: one ``result.npz`` per run, written atomically, checked on reading.

Members of the zip archive (numpy ``.npz``, no pickles)::

    t, s                 sample times and material points (dimensionless: units of L/c and L)
    field_<name>         (n_t, N, 3) or (n_t, N) nodal fields, global components, dimensionless
    meta                 JSON text: format, scene (TOML), solver, status, message, stats, metrics,
                         and ``si``: the unit scales of an SI scene (``length_m``, ``time_s``,
                         ``speed_m_per_s``, ``force_N``, ``power_W``; null for a dimensionless one),
                         by which the arrays convert to SI; ``metrics.si`` holds the SI observables

Every member carries the zip CRC-32, so a corrupted or truncated file is
detected when read. The file is written under a temporary name and renamed,
so a killed writer never leaves a half file under the final name
(:func:`fem_rod.io.files.atomic_write`). (Not HDF5: h5py's wheels bundle an HDF5
that clashes with the one DOLFINx loads.) :func:`read_result` refuses, with the
path and the reason, anything that is not a complete result file: another
archive, a hand-made one missing members, a truncated or damaged one.
"""
from __future__ import annotations

import csv
import json
import zipfile
from dataclasses import asdict
from pathlib import Path
from typing import Iterable, Optional

import numpy as np

from fem_rod.io.files import InputFileError, atomic_write, decode_file, write_npz
from fem_rod.scene.text import scene_to_toml
from fem_rod.scene.loader import SceneError, scene_from_toml_text
from fem_rod.scene.model import Scales, Scene
from fem_rod.trajectory import SAMPLE_FIELDS
from fem_rod.trajectory import Trajectory

FORMAT = "fem_rod-result-1"
META_KEYS = ("scene", "solver", "status", "message", "stats", "metrics")
# What the figures, animations and VTK writers read; a file without them is not a whole result.
REQUIRED_FIELDS = ("r", "tangent", "normal", "V", "Omega", "M", "T", "F", "Q", "eps", "muscle_power")

__all__ = ["FORMAT", "ResultFileError", "atomic_write", "write_result", "read_result", "write_period_csv",
           "finite_or_none", "si_scales"]


class ResultFileError(InputFileError):
    """A result file that is missing, truncated, corrupted or of another format."""


def si_scales(scales: Scales) -> Optional[dict]:
    """The unit scales of an SI scene (factors from the dimensionless arrays to SI); None otherwise."""
    if scales.units != "SI":
        return None
    L, m, c = scales.length, scales.mass_per_length, scales.speed
    return {"length_m": L, "time_s": L / c, "speed_m_per_s": c, "mass_per_length_kg_per_m": m,
            "force_N": m * c ** 2, "power_W": m * c ** 3}


def write_result(path: str | Path, scene: Scene, trajectory: Trajectory, *, solver: str, status: str,
                 message: str = "", stats: Optional[dict] = None, metrics: Optional[dict] = None) -> Path:
    meta = {"format": FORMAT, "scene": scene_to_toml(scene), "solver": solver, "status": status,
            "message": message, "stats": stats or {}, "metrics": metrics or {}, "si": si_scales(scene.scales)}
    arrays = {"t": trajectory.t, "s": trajectory.s, "meta": np.array(json.dumps(_json_safe(meta), allow_nan=False))}
    arrays.update({f"field_{name}": values for name, values in trajectory.fields.items()})

    return atomic_write(Path(path), lambda tmp: write_npz(tmp, arrays))


def read_result(path: str | Path, required: Iterable[str] = REQUIRED_FIELDS) -> tuple[Scene, Trajectory, dict]:
    """(scene, trajectory, attributes); raises :class:`ResultFileError` on a bad file.

    ``required``: the fields the file must hold (default every sampled field; the animation's
    own scratch file holds only what it draws)."""
    path = Path(path)
    try:
        meta, t, s, fields = decode_file(path, "result file", lambda p: _load_archive(p, tuple(required)))
    except ResultFileError:
        raise
    except InputFileError as exc:
        raise ResultFileError(path, exc.reason) from None
    try:
        scene = scene_from_toml_text(meta["scene"])
    except SceneError as exc:
        raise ResultFileError(path, f"its stored scene is invalid ({'; '.join(exc.problems)})") from None
    attrs = {k: meta[k] for k in META_KEYS if k != "scene"}
    attrs["si"] = meta.get("si")
    return scene, Trajectory(s, t, fields), attrs


def _load_archive(path: Path, required: tuple[str, ...] = REQUIRED_FIELDS):
    """(meta, t, s, fields) of a result archive, every member checked; ResultFileError if one is wrong."""
    fail = lambda reason: ResultFileError(path, reason)  # noqa: E731
    try:
        archive = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise fail(f"corrupted or truncated result file, or not one at all: numpy cannot open it ({exc})") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise fail("not a result file: a single numpy array, not a result archive (.npz)")
    with archive:
        missing = [name for name in ("meta", "t", "s") if name not in archive.files]
        if missing:
            raise fail(f"not a fem_rod result file, or a corrupted or truncated one: the archive lacks "
                       f"{', '.join(missing)}")
        try:
            meta = json.loads(str(archive["meta"]))
        except json.JSONDecodeError as exc:
            raise fail(f"damaged result file: its meta data is not JSON ({exc})") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            found = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
            raise fail(f"not a fem_rod result file (format {found!r}, expected {FORMAT!r})")
        lacking = [key for key in META_KEYS if key not in meta]
        if lacking or not isinstance(meta["scene"], str):
            raise fail(f"incomplete result file: its meta data lacks {', '.join(lacking) or 'the scene text'}")
        t, s = archive["t"], archive["s"]
        fields = {name[len("field_"):]: archive[name] for name in archive.files if name.startswith("field_")}
    if t.ndim != 1 or s.ndim != 1 or t.size < 1 or s.size < 2 or t.dtype.kind != "f" or s.dtype.kind != "f":
        raise fail(f"damaged result file: t {t.shape} and s {s.shape} must be 1-D float arrays (s of 2 or more)")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0) or not np.all(np.isfinite(s)):
        raise fail("damaged result file: its times t and material points s must be finite, t non-decreasing")
    absent = [name for name in required if name not in fields]
    if absent:
        raise fail(f"incomplete result file: no field {', '.join(absent)}")
    for name, values in fields.items():
        comps = SAMPLE_FIELDS.get(name)
        expected = (t.size, s.size) if comps == 1 else (t.size, s.size, comps) if comps else values.shape
        if values.shape != expected or values.dtype.kind != "f":
            raise fail(f"damaged result file: field {name!r} has shape {values.shape} ({values.dtype}), "
                       f"expected {expected} floats")
        if not np.all(np.isfinite(values)):   # a run never records one; nothing can be drawn or measured from it
            sample = int(np.flatnonzero((~np.isfinite(values.reshape(t.size, -1))).any(axis=1))[0])
            raise fail(f"damaged result file: field {name} has NaN or infinite values (first at sample {sample}, "
                       f"t = {t[sample]:.6g}); allowed: finite values")
    return meta, t, s, fields


def _json_safe(value):
    """NaN and infinities become None, recursively (strict JSON, never a bare NaN)."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return finite_or_none(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def json_text(value, **options) -> str:
    """Strict JSON text of ``value`` (NaN/inf as null, ``allow_nan=False``): every JSON the package prints."""
    return json.dumps(_json_safe(value), allow_nan=False, **options)


def write_period_csv(path: str | Path, per_period: list, scales: Optional[Scales] = None) -> Path:
    """One row per measured period (see :class:`fem_rod.observables.gait.PeriodMetrics`).

    Lengths in L and times in L/c; an SI scene (``scales``) adds the same in metres and seconds
    (``t_start_s``, ``t_end_s``, ``dx_m``, ``dy_m``, ``dz_m``, ``stride_m``, ``d_tail_m``, ``d_head_m``).
    """
    rows = [asdict(p) if not isinstance(p, dict) else p for p in per_period]
    si = si_scales(scales) if scales is not None else None

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="") as handle:
            writer = csv.writer(handle)
            header = ["period", "t_start", "t_end", "dx", "dy", "dz", "stride", "d_tail", "d_head", "shape_ratio"]
            if si:
                header += ["t_start_s", "t_end_s", "dx_m", "dy_m", "dz_m", "stride_m", "d_tail_m", "d_head_m"]
            writer.writerow(header)
            for row in rows:
                values = [row["index"], row["t_start"], row["t_end"], *row["displacement"], row["stride"],
                          row["d_tail"], row["d_head"], "" if row["shape_ratio"] is None else row["shape_ratio"]]
                if si:
                    L, time = si["length_m"], si["time_s"]
                    values += [row["t_start"] * time, row["t_end"] * time, *(d * L for d in row["displacement"]),
                               row["stride"] * L, row["d_tail"] * L, row["d_head"] * L]
                writer.writerow(values)

    return atomic_write(Path(path), write)


def finite_or_none(value):
    """JSON-safe float: NaN and infinities become None (never a silent NaN in a report)."""
    if value is None:
        return None
    value = float(value)
    return value if np.isfinite(value) else None
