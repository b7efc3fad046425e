"""The safe-RL study's result files: save, load, and unite several into one result.

A study's result (:func:`~.ppo_study.run_study`) is saved as JSON (:func:`save_json`, gzip for
``*.gz``). Several saved results (e.g. one per env, run at different commits and times) unite
into one (:func:`merge_results`) when they were run with the same settings except
:data:`MERGE_FREE` and share no cell; the united result keeps every run in ``sources``
(:func:`sources_of`: command, env ids, wall time, workers, code commit), which the report lists.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path
from typing import Any

__all__ = ["MERGE_FREE", "load_json", "load_results", "merge_results", "save_json",
           "sources_of"]

#: The settings in which results united into one report may differ.
MERGE_FREE = ("env_ids", "workers")


def save_json(result: dict[str, Any], path: str | Path) -> None:
    """Write the full result (every episode record) as JSON (gzip-compressed for ``*.gz``).

    The file's folder is created if missing.
    """
    text = json.dumps(result, default=float)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    if str(path).endswith(".gz"):
        Path(path).write_bytes(gzip.compress(text.encode()))
    else:
        Path(path).write_text(text)


def load_json(path: str | Path) -> Any:
    """Read a result written by :func:`save_json` (plain or ``*.gz``)."""
    raw = Path(path).read_bytes()
    return json.loads(gzip.decompress(raw) if str(path).endswith(".gz") else raw)


def sources_of(result: dict[str, Any], path: str | None = None) -> list[dict[str, Any]]:
    """Where a result came from: one entry per run (command, env ids, wall time, workers, commit).

    A merged result keeps its ``sources``; a single run's come from its own fields (a field it
    does not record is ``None``: "not recorded" in the report).
    """
    if result.get("sources"):
        return list(result["sources"])
    cfg = result["config"]
    return [{"path": path, "command": result.get("command"), "env_ids": list(cfg["env_ids"]),
             "wall_s": result.get("wall_s"), "workers": cfg.get("workers"),
             "commit": result.get("commit"), "dirty": result.get("dirty")}]


def load_results(paths: list[str]) -> list[dict[str, Any]]:
    """Read saved results (:func:`save_json`); a missing or foreign file is a ``ValueError``."""
    out = []
    for p in paths:
        try:
            r = load_json(p)
        except FileNotFoundError:
            raise ValueError(f"no result file {p!r} (give the --json file of a study)") from None
        except (OSError, ValueError) as e:  # gzip.BadGzipFile is an OSError
            raise ValueError(f"{p!r} is not a saved study result (JSON, or gzip JSON for *.gz):"
                             f" {type(e).__name__}: {e}") from None
        if not isinstance(r, dict) or "config" not in r or "cells" not in r:
            raise ValueError(f"{p!r} is JSON but not a study result: it needs 'config' and "
                             f"'cells' (got {sorted(r) if isinstance(r, dict) else type(r)})")
        out.append(r)
    return out


_MISSING = object()


def _short(v: Any) -> str:
    if v is _MISSING:
        return "(missing)"
    t = json.dumps(v)
    return t if len(t) <= 80 else t[:77] + "..."


def merge_results(results: list[dict[str, Any]], names: list[str]) -> dict[str, Any]:
    """One result from saved runs (``names``: their files) that differ only in env ids / workers.

    The cells are joined, the env ids united (in order of appearance), the wall times summed and
    every run kept in ``sources`` (:func:`sources_of`).

    Raises
    ------
    ValueError
        No results; two results whose settings differ in anything but :data:`MERGE_FREE` (the
        differing fields and their values are named); or a cell (arm, env, noise, seed) that
        two results (or one, twice) hold.
    """
    if not results or len(results) != len(names):
        raise ValueError(f"merge_results needs one name per result, got {len(results)} results "
                         f"and {len(names)} names")
    first = results[0]["config"]
    for name, r in zip(names[1:], results[1:], strict=True):
        cfg = r["config"]
        diff = [k for k in dict.fromkeys([*first, *cfg])
                if k not in MERGE_FREE and first.get(k, _MISSING) != cfg.get(k, _MISSING)]
        if diff:
            vals = "; ".join(f"{k}: {_short(first.get(k, _MISSING))} vs "
                             f"{_short(cfg.get(k, _MISSING))}" for k in diff)
            raise ValueError(f"{name} and {names[0]} were run with different settings ({vals});"
                             f" one report unites only results that differ in "
                             f"{' / '.join(MERGE_FREE)} (run the missing envs with the same "
                             f"flags)")
    seen: dict[tuple[Any, ...], str] = {}
    dup = []
    for name, r in zip(names, results, strict=True):
        for c in r["cells"]:
            k = (c["arm"], c["env_id"], bool(c["noisy"]), int(c["seed"]))
            if k in seen:
                dup.append(f"{k[0]} {k[1]} noisy={k[2]} seed {k[3]} ({seen[k]} and {name})")
            seen[k] = name
    if dup:
        raise ValueError(f"{len(dup)} cells are in more than one result, e.g. "
                         f"{'; '.join(dup[:3])}: give each cell's result once")
    srcs = [s for name, r in zip(names, results, strict=True) for s in sources_of(r, name)]
    env_ids = list(dict.fromkeys(e for r in results for e in r["config"]["env_ids"]))
    return {"config": {**first, "env_ids": env_ids}, "cells": [c for r in results for c in
                                                               r["cells"]],
            "wall_s": float(sum(float(r.get("wall_s", 0.0)) for r in results)),
            "sources": srcs}
