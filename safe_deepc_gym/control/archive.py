"""The file format of saved policies and shields: one ``.npz`` with a JSON metadata entry.

An archive holds numeric arrays (the recorded data, the safe sets as halfspaces, weights) and
one array ``metadata_json`` (a JSON string): the ``format`` tag of the saved object, the
``format_version``, the ``library_version`` that wrote it, the ``env_id`` and the ``scene``
(name, SHA-256 of its JSON form, the JSON form itself) plus the object's own settings. Nothing
is pickled: archives are read with ``np.load(allow_pickle=False)``. Loading checks the tag, the
version, the metadata entries the object needs (:func:`require_meta`) and every array's shape
(:func:`require`); :func:`check_env` checks an env's id, scene (:func:`check_scene` names the
first difference), input set and outputs against the stored ones. Problems raise
:class:`PersistenceError` (a ``ValueError``).
Used by :mod:`~safe_deepc_gym.control.persistence` and
:mod:`~safe_deepc_gym.wrappers.filter_persistence`.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from collections.abc import Iterable
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np

from safe_deepc_gym.data.iodata import DataError, IOData
from safe_deepc_gym.planning.plan import jsonable

__all__ = [
    "FORMAT_VERSION",
    "PersistenceError",
    "check_env",
    "check_scene",
    "data_arrays",
    "data_from_arrays",
    "env_id_of",
    "jsonable",
    "library_version",
    "read_archive",
    "require",
    "require_meta",
    "scene_record",
    "write_archive",
]

#: Version of the archive layout written by this library (read: this version only).
FORMAT_VERSION = 1


class PersistenceError(ValueError):
    """A saved policy or shield that cannot be read, or does not fit the given env."""


def library_version() -> str:
    """The installed ``safe_deepc_gym`` version (``"unknown"`` when not installed)."""
    try:
        return importlib_metadata.version("safe_deepc_gym")
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


def env_id_of(env: Any) -> str | None:
    """The registered id of ``env`` (or of its base env), ``None`` for an unregistered env."""
    if env is None:
        return None
    spec = getattr(env, "spec", None) or getattr(getattr(env, "unwrapped", None), "spec", None)
    return None if spec is None else str(spec.id)


def scene_record(scene: Any, planning: bool = False) -> dict[str, Any] | None:
    """``{"name", "sha256", "scene", "planning"}`` of a :class:`~safe_deepc_gym.scenes.Scene`.

    ``planning``: the scene of a plan, whose ``d_min`` may include a planning margin (an env
    then fits if its ``d_min`` is not larger). ``None`` for ``scene=None``.
    """
    if scene is None:
        return None
    d = jsonable(scene.to_dict())
    text = json.dumps(d, sort_keys=True)
    return {"name": d.get("name", ""), "sha256": hashlib.sha256(text.encode()).hexdigest(),
            "scene": d, "planning": bool(planning)}


def check_scene(path: Path, stored: dict[str, Any] | None, scene: Any, fix: str) -> None:
    """Raise :class:`PersistenceError` naming the first field where ``scene`` differs.

    Parameters
    ----------
    path : Path
        The archive (for the message).
    stored : dict or None
        The archive's :func:`scene_record` (None: nothing to check).
    scene : Scene
        The env's scene.
    fix : str
        How to fix a mismatch (appended to the message).
    """
    if stored is None:
        return
    now = scene_record(scene)
    if now is None or now["sha256"] == stored["sha256"]:
        return
    old, new = stored["scene"], now["scene"]
    keys = ["name", "workspace", "obstacles", "target", "d_min", "start"]
    if stored.get("planning"):  # sets planned for a larger d_min keep a smaller one too
        keys.remove("d_min")
        if new["d_min"] > old["d_min"] + 1e-12:
            keys.insert(0, "d_min")
    for key in keys:
        if old.get(key) != new.get(key):
            detail = _difference(key, old.get(key), new.get(key))
            break
    else:
        if stored.get("planning"):
            return
        detail = "a field outside name/workspace/obstacles/target/d_min/start"
    raise PersistenceError(
        f"{path} was saved for scene {old.get('name')!r} (sha256 {stored['sha256'][:12]}), the "
        f"env has scene {new.get('name')!r} (sha256 {now['sha256'][:12]}): {detail} differs. "
        f"{fix}"
    )


def check_env(path: Path, meta: dict[str, Any], env: Any, *, what: str, verb: str, how: str,
              input_sets: tuple[tuple[np.ndarray, np.ndarray],
                                tuple[np.ndarray, np.ndarray]] | None = None,
              outputs: tuple[list[int], list[int]] | None = None) -> None:
    """Raise :class:`PersistenceError` if ``env`` is not the one the archive was saved for.

    Checked in this order: the registered env id, the scene (:func:`check_scene`), the input
    set ``U`` and the position outputs; the first mismatch raises, naming both sides and the fix.

    Parameters
    ----------
    path : Path
        The archive (for the message).
    meta : dict
        Its metadata (``env_id``, ``scene``).
    env : gymnasium.Env
        The env to load into.
    what : str
        The saved object as the message calls it (``"policy"``, ``"shield"``).
    verb, how : str
        How to make a new one for ``env`` instead: ``f"{verb} a new {what} with {how}"``.
    input_sets : ((A, b), (A, b)), optional
        The env's ``U`` and the stored one as halfspaces (None: not checked).
    outputs : (list, list), optional
        The env's position outputs and the stored ones (None: not checked).
    """
    stored_id, env_id = meta.get("env_id"), env_id_of(env)
    if stored_id is not None and env_id is not None and stored_id != env_id:
        raise PersistenceError(
            f"{path} was saved for env {stored_id!r}, got {env_id!r}: load it with "
            f"gym.make({stored_id!r}) or {verb} a new {what} with {how}")
    check_scene(path, meta.get("scene"), getattr(env.unwrapped, "scene", None),
                f"Load the {what} into an env with the stored scene (gym.make(id, scene=...)) "
                f"or {verb} a new one for this scene with {how}.")
    if input_sets is not None:
        (A, b), (sA, sb) = input_sets  # noqa: N806
        if A.shape != sA.shape or not (np.allclose(A, sA) and np.allclose(b, sb)):
            raise PersistenceError(
                f"{path}: the env's input set U ({A.shape[0]} facets, b = {b.tolist()}) is not "
                f"the stored one ({sA.shape[0]} facets, b = {sb.tolist()}); use the env the "
                f"{what} was saved for")
    if outputs is not None and list(outputs[0]) != list(outputs[1]):
        raise PersistenceError(
            f"{path}: the env's position outputs {list(outputs[0])} are not the stored "
            f"{list(outputs[1])}; use the env the {what} was saved for")


def _difference(key: str, old: Any, new: Any) -> str:
    if key == "obstacles" and isinstance(old, list) and isinstance(new, list):
        if len(old) != len(new):
            return f"the number of obstacles ({len(old)} stored, {len(new)} in the env)"
        i = next(i for i, (a, b) in enumerate(zip(old, new, strict=True)) if a != b)
        return f"obstacle {i}"
    if key in ("d_min", "name", "start"):
        return f"{key} ({old!r} stored, {new!r} in the env)"
    return f"the {key}"


def write_archive(path: str | os.PathLike[str], kind: str, meta: dict[str, Any],
                  arrays: dict[str, np.ndarray]) -> Path:
    """Write ``arrays`` and the JSON of ``meta`` (tagged ``kind``) to ``path`` (.npz added).

    Raises
    ------
    PersistenceError
        If ``meta`` is not JSON-serialisable (named) or an array holds Python objects.
    """
    p = Path(path)
    if p.suffix != ".npz":
        p = p.with_suffix(p.suffix + ".npz")
    head = {"format": kind, "format_version": FORMAT_VERSION,
            "library_version": library_version()}
    try:
        text = json.dumps({**head, **jsonable(meta)})
    except TypeError as e:
        raise PersistenceError(
            f"cannot save {kind}: a setting is not JSON-serialisable ({e}); settings must be "
            "numbers, strings, lists or dicts of them (no pickle)") from e
    out: dict[str, np.ndarray] = {"metadata_json": np.array(text)}
    for k, v in arrays.items():
        a = np.asarray(v)
        if a.dtype == object:
            raise PersistenceError(f"cannot save {kind}: array {k!r} holds Python objects")
        out[k] = a
    np.savez(p, **out)  # type: ignore[arg-type]
    return p


def read_archive(path: str | os.PathLike[str], kind: str
                 ) -> tuple[Path, dict[str, Any], dict[str, np.ndarray]]:
    """``(path, metadata, arrays)`` of an archive of ``kind`` written by :func:`write_archive`.

    Raises
    ------
    FileNotFoundError
        No file at ``path``.
    PersistenceError
        Not an npz archive (corrupted), another format tag, an unsupported version, or
        metadata that is not a JSON object.
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no saved {kind} at {p}")
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError, KeyError) as e:
        raise PersistenceError(
            f"cannot read {p} as an .npz archive ({type(e).__name__}: {e}); the file is "
            f"corrupted or not written by save(): save the {kind} again") from e
    if "metadata_json" not in arrays:
        raise PersistenceError(f"{p} has no metadata_json entry (arrays {sorted(arrays)}): it "
                               f"is not a saved {kind}")
    try:
        meta = json.loads(str(arrays.pop("metadata_json")))
    except json.JSONDecodeError as e:
        raise PersistenceError(f"{p}: the metadata is not valid JSON ({e})") from e
    if not isinstance(meta, dict):
        raise PersistenceError(f"{p}: the metadata must be a JSON object")
    if meta.get("format") != kind:
        raise PersistenceError(
            f"{p} holds {meta.get('format')!r}, not {kind!r}: load it with the class that "
            "saved it")
    if meta.get("format_version") != FORMAT_VERSION:
        raise PersistenceError(
            f"{p}: format version {meta.get('format_version')!r} (written by safe_deepc_gym "
            f"{meta.get('library_version')}) is not supported; this library "
            f"({library_version()}) reads version {FORMAT_VERSION}: save it again with this "
            "version")
    return p, meta, arrays


def require_meta(path: Path, meta: dict[str, Any], keys: Iterable[str]) -> None:
    """Check that the metadata ``meta`` of the archive at ``path`` has every entry of ``keys``.

    Raises
    ------
    PersistenceError
        Naming the file, every missing entry and the entries it has: the file is incomplete
        (cut short or written by another program); save the object again.
    """
    missing = [k for k in keys if k not in meta]
    if missing:
        what = meta.get("format", "object")
        raise PersistenceError(
            f"{path}: the metadata has no {', '.join(map(repr, missing))} "
            f"entr{'y' if len(missing) == 1 else 'ies'} (it has {sorted(meta)}): the file is "
            f"incomplete; save the {what} again with save()")


def require(path: Path, arrays: dict[str, np.ndarray], key: str,
            shape: tuple[int | None, ...] | None, kind: str = "f") -> np.ndarray:
    """``arrays[key]`` checked for its dimensions and sizes (None: any) and its dtype kind."""
    if key not in arrays:
        raise PersistenceError(f"{path}: array {key!r} is missing (the file is incomplete)")
    a = arrays[key]
    shape = a.shape if shape is None else shape
    ok = a.ndim == len(shape) and all(s is None or s == n for s, n in zip(shape, a.shape,
                                                                          strict=False))
    if not ok or a.dtype.kind not in kind:
        want = "x".join("?" if s is None else str(s) for s in shape) or "scalar"
        raise PersistenceError(
            f"{path}: array {key!r} has shape {a.shape} and dtype {a.dtype}, expected "
            f"{want} of kind {kind!r}: the file is corrupted, save it again")
    return a


def data_arrays(data: IOData, prefix: str = "data") -> tuple[dict[str, np.ndarray],
                                                             dict[str, Any]]:
    """The arrays and the metadata entry of ``data`` (see :func:`data_from_arrays`)."""
    arrays = {f"{prefix}.u": data.u, f"{prefix}.y": data.y,
              f"{prefix}.starts": np.asarray(data.starts, dtype=np.int64)}
    meta = {"dt": float(data.dt), "metadata": jsonable(dict(data.metadata))}
    try:
        json.dumps(meta)
    except TypeError:  # a metadata value that is not JSON: kept as its repr
        meta["metadata"] = json.loads(json.dumps(meta["metadata"], default=repr))
    return arrays, meta


def data_from_arrays(path: Path, arrays: dict[str, np.ndarray], meta: dict[str, Any],
                     prefix: str = "data") -> IOData:
    """The :class:`IOData` stored by :func:`data_arrays` (shapes checked)."""
    u = require(path, arrays, f"{prefix}.u", (None, None))
    y = require(path, arrays, f"{prefix}.y", (u.shape[0], None))
    starts = require(path, arrays, f"{prefix}.starts", (None,), kind="iu")
    try:
        return IOData(u, y, float(meta["dt"]), tuple(int(s) for s in starts),
                      dict(meta.get("metadata", {})))
    except (DataError, KeyError, TypeError) as e:
        raise PersistenceError(f"{path}: the stored data are invalid ({e!r})") from e
