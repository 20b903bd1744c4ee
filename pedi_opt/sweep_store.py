"""Storage of a sweep: an append-only JSON-lines table plus one warm-start state per case.

Layout of a sweep's OUTDIR::

    sweep.json        the sweep file and its expanded cases (written once, atomically)
    results.jsonl     one JSON object per finished case, appended and fsync'ed as each case ends
    states/NNNNN.npz  the NLP's primal/dual point of each case that produced one (warm starts, atlas)

Why JSON lines: a record is one ``write`` of one line followed by ``fsync``, so a sweep
killed at any instant (even ``kill -9``) leaves every finished case intact and at worst one
truncated last line, which :func:`read_results` skips and :meth:`SweepStore.open_for_append`
cuts off before appending. It needs no extra dependency (Parquet needs pyarrow, and a
Parquet file cannot be appended to row by row), it is readable with ``jq``/``pandas.read_json
(lines=True)``, and it diffs as text. A case's state is written (to a temporary name, then
renamed) *before* its record, so a record never points at a missing state.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .exceptions import ProblemFileError
from .solution import write_json_atomic

__all__ = ["SweepStore", "read_results", "TIMING_FIELDS", "result_table"]

TIMING_FIELDS = ("solve_time_s", "wall_time_s", "worker")
"""Record fields that depend on the machine and on scheduling, not on the case: they are
left out when two sweeps' tables are compared."""


def _iter_lines(path: Path) -> Iterator[tuple[int, dict]]:
    """(byte offset after the line, record) of every complete, parseable line."""
    with open(path, "rb") as fh:
        offset = 0
        for raw in fh:
            end = offset + len(raw)
            if raw.endswith(b"\n"):
                try:
                    rec = json.loads(raw)
                except json.JSONDecodeError:
                    rec = None
                if isinstance(rec, dict) and "index" in rec:
                    yield end, rec
            offset = end


def read_results(path: str | Path) -> list[dict]:
    """Every complete record of a results.jsonl, sorted by case index (last record of a case wins).

    A truncated last line (a sweep killed mid-write) is ignored.
    """
    path = Path(path)
    if not path.is_file():
        return []
    by_index: dict[int, dict] = {}
    for _, rec in _iter_lines(path):
        by_index[int(rec["index"])] = rec
    return [by_index[i] for i in sorted(by_index)]


def result_table(records: list[dict], drop_timing: bool = True) -> list[dict]:
    """Records as comparable rows: timing fields dropped, sorted by index."""
    rows = []
    for r in sorted(records, key=lambda r: r["index"]):
        rows.append({k: v for k, v in r.items() if not (drop_timing and k in TIMING_FIELDS)})
    return rows


def _finite(x):
    """NaN and infinities -> None, so that the table is strict JSON (jq and others reject NaN)."""
    if isinstance(x, float):
        return x if np.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, np.generic):
        return _finite(x.item())
    return x


class SweepStore:
    """The files of one sweep in ``outdir`` (see the module docstring)."""

    def __init__(self, outdir: str | Path):
        self.outdir = Path(outdir)
        self.manifest_path = self.outdir / "sweep.json"
        self.results_path = self.outdir / "results.jsonl"
        self.states_dir = self.outdir / "states"
        self._fh = None

    # -- manifest -------------------------------------------------------------------------------
    @staticmethod
    def fingerprint(manifest: dict) -> str:
        """Hash of what decides the cases' results (sweep spec, base problem, case inputs)."""
        keep = {k: manifest[k] for k in ("spec", "base_problem", "cases")}
        return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]

    def create(self, manifest: dict, resume: bool) -> list[dict]:
        """Prepare OUTDIR for a run; returns the records already finished (``resume``).

        Raises:
            ProblemFileError: OUTDIR holds another sweep, or results without ``resume``.
        """
        manifest = dict(manifest, fingerprint=self.fingerprint(manifest))
        if self.outdir.exists() and not self.outdir.is_dir():
            raise ProblemFileError(f"{self.outdir}: output path exists and is not a directory")
        self.outdir.mkdir(parents=True, exist_ok=True)
        self.states_dir.mkdir(exist_ok=True)
        done = read_results(self.results_path)
        if self.manifest_path.is_file():
            old = self.load_manifest()
            if old.get("fingerprint") != manifest["fingerprint"]:
                raise ProblemFileError(f"{self.outdir}: holds results of a different sweep (its sweep.json "
                                       "differs); choose another OUTDIR")
            if done and not resume:
                raise ProblemFileError(f"{self.outdir}: already holds {len(done)} finished case(s); pass --resume "
                                       "to finish the rest, or choose another OUTDIR")
        elif done:
            raise ProblemFileError(f"{self.outdir}: results.jsonl without sweep.json; not a pedi_opt sweep folder")
        write_json_atomic(self.manifest_path, manifest)
        return done

    def load_manifest(self) -> dict:
        """The sweep.json of OUTDIR (raises a one-line ProblemFileError if absent or corrupt)."""
        if not self.manifest_path.is_file():
            raise ProblemFileError(f"{self.outdir}: not a sweep folder (no sweep.json)")
        try:
            return json.loads(self.manifest_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise ProblemFileError(f"{self.manifest_path}: corrupt sweep manifest ({err})") from None

    def records(self) -> list[dict]:
        """Finished records, sorted by case index."""
        return read_results(self.results_path)

    # -- appending ------------------------------------------------------------------------------
    def open_for_append(self) -> None:
        """Open results.jsonl for appending, first cutting off a truncated last line."""
        if self.results_path.is_file():
            good = 0
            for end, _ in _iter_lines(self.results_path):
                good = end
            size = self.results_path.stat().st_size
            if good < size:
                with open(self.results_path, "r+b") as fh:
                    fh.truncate(good)
        self._fh = open(self.results_path, "ab")

    def append(self, record: dict, state: dict | None = None) -> None:
        """Store one finished case: its state first (atomic rename), then its record (one fsync'ed line)."""
        if state is not None:
            self.write_state(int(record["index"]), state)
        line = (json.dumps(_finite(record), sort_keys=True, allow_nan=False) + "\n").encode()
        self._fh.write(line)
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        """Close results.jsonl (every record is already on disk)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    # -- warm-start states ----------------------------------------------------------------------
    def state_path(self, index: int) -> Path:
        """Where the NLP state of case ``index`` is stored."""
        return self.states_dir / f"{index:05d}.npz"

    def write_state(self, index: int, state: dict) -> None:
        """Save an NLP state (``layout``, ``x``, ``lam_g``, ``cost_scale``) atomically."""
        fd, tmp = tempfile.mkstemp(dir=self.states_dir, prefix=f".{index:05d}.", suffix=".npz")
        os.close(fd)
        try:
            np.savez_compressed(tmp, x=np.asarray(state["x"], float), lam_g=np.asarray(state["lam_g"], float),
                                cost_scale=np.asarray(float(state.get("cost_scale") or 0.0)),
                                layout=np.asarray(json.dumps(state["layout"], sort_keys=True)))
            with open(tmp, "rb+") as fh:  # on disk before the record that points at it
                os.fsync(fh.fileno())
            os.replace(tmp, self.state_path(index))
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    def read_state(self, index: int) -> dict[str, Any] | None:
        """The stored NLP state of a case as a ``nlp_state`` dict, or None."""
        p = self.state_path(index)
        if not p.is_file():
            return None
        try:
            with np.load(p) as z:
                cs = float(z["cost_scale"])
                return {"x": z["x"].tolist(), "lam_g": z["lam_g"].tolist(), "cost_scale": cs if cs > 0 else None,
                        "layout": json.loads(str(z["layout"]))}
        except (OSError, ValueError, KeyError):
            return None
