"""Save and load :class:`~safe_deepc_gym.data.iodata.IOData` as ``.npz`` (no pickle).

File layout (format version 1): arrays ``format`` (the string ``"safe_deepc_gym.IOData"``),
``format_version`` (int), ``u`` (T, n_u) float64, ``y`` (T, n_y) float64, ``dt`` (scalar),
``starts`` (n_experiments,) int64 and ``metadata_json`` (a JSON string). Loading uses
``allow_pickle=False`` and checks the version and every shape; problems raise
:class:`~safe_deepc_gym.data.iodata.DataFormatError` (a ``ValueError``).
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np

from safe_deepc_gym.data.iodata import DataError, DataFormatError, IOData

__all__ = ["FORMAT_VERSION", "load_data", "save_data"]

FORMAT_VERSION = 1
_MAGIC = "safe_deepc_gym.IOData"
_KEYS = ("format", "format_version", "u", "y", "dt", "starts", "metadata_json")


def _json_default(o: object) -> object:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    return repr(o)


def save_data(path: str | os.PathLike[str], data: IOData) -> Path:
    """Write ``data`` to ``path`` (``.npz`` appended if missing).

    Parameters
    ----------
    path : str or path-like
    data : IOData

    Returns
    -------
    Path
        The written file.
    """
    p = Path(path)
    if p.suffix != ".npz":
        p = p.with_suffix(p.suffix + ".npz")
    meta = json.dumps(dict(data.metadata), default=_json_default)
    np.savez(
        p,
        format=np.array(_MAGIC),
        format_version=np.array(FORMAT_VERSION, dtype=np.int64),
        u=data.u,
        y=data.y,
        dt=np.array(data.dt, dtype=np.float64),
        starts=np.array(data.starts, dtype=np.int64),
        metadata_json=np.array(meta),
    )
    return p


def load_data(path: str | os.PathLike[str]) -> IOData:
    """Read a data set written by :func:`save_data`.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    IOData

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    DataFormatError
        If the file is not a valid archive, is of another format or version, or has inconsistent
        shapes or values.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no data file at {p}")
    try:
        with np.load(p, allow_pickle=False) as z:
            missing = [k for k in _KEYS if k not in z.files]
            if missing:
                raise DataFormatError(
                    f"{p} is not a safe_deepc_gym data file: missing arrays {missing} "
                    f"(found {sorted(z.files)}); write it with save_data"
                )
            arrays = {k: z[k] for k in _KEYS}
    except DataFormatError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as e:
        raise DataFormatError(
            f"cannot read {p} as an .npz data file ({type(e).__name__}: {e}); the file is "
            "corrupted or not written by save_data: re-collect or restore it"
        ) from e
    if str(arrays["format"]) != _MAGIC:
        raise DataFormatError(f"{p}: format tag {str(arrays['format'])!r}, expected {_MAGIC!r}")
    version = int(arrays["format_version"])
    if version != FORMAT_VERSION:
        raise DataFormatError(
            f"{p}: format version {version} is not supported (this library reads version "
            f"{FORMAT_VERSION}); upgrade safe_deepc_gym or re-save the data"
        )
    u, y, starts = arrays["u"], arrays["y"], arrays["starts"]
    if u.ndim != 2 or y.ndim != 2 or u.shape[0] != y.shape[0]:
        raise DataFormatError(
            f"{p}: u {u.shape} and y {y.shape} must be 2-D with the same number of rows"
        )
    if u.dtype.kind != "f" or y.dtype.kind != "f":
        raise DataFormatError(f"{p}: u and y must be float arrays, got {u.dtype}, {y.dtype}")
    if starts.ndim != 1 or starts.dtype.kind not in "iu":
        raise DataFormatError(f"{p}: starts must be a 1-D integer array, got {starts.shape}")
    try:
        meta = json.loads(str(arrays["metadata_json"]))
    except json.JSONDecodeError as e:
        raise DataFormatError(f"{p}: metadata is not valid JSON ({e})") from e
    if not isinstance(meta, dict):
        raise DataFormatError(f"{p}: metadata must be a JSON object, got {type(meta).__name__}")
    try:
        return IOData(u, y, float(arrays["dt"]), tuple(int(s) for s in starts), meta)
    except DataError as e:
        raise DataFormatError(f"{p}: invalid data ({e})") from e
