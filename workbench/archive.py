"""The study archive: one SQLite file per study, every evaluation stored in a transaction.

An evaluation is keyed by the exact bits of its design vector and by its fidelity (what the
result depends on besides the design). Re-running a study looks every candidate up first, so
nothing is evaluated twice, and an interrupted study resumes where it stopped: the optimiser is
deterministic for a seed, and archived results are returned bit for bit (floats are stored as
8-byte IEEE values and as ``repr`` JSON), so the resumed run follows the same path.

Writes are batched per generation in one ``BEGIN IMMEDIATE`` transaction: a crash loses at most
the batch in flight, never a stored record, and SQLite's journal keeps the file consistent.
"""

from __future__ import annotations

import json
import os
import sqlite3
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from workbench.errors import InputError

SCHEMA_VERSION = 1

_DDL = """
BEGIN IMMEDIATE;
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS fidelities (id INTEGER PRIMARY KEY, key TEXT UNIQUE NOT NULL);
CREATE TABLE IF NOT EXISTS evaluations (
    id INTEGER PRIMARY KEY,
    fidelity_id INTEGER NOT NULL REFERENCES fidelities(id),
    design_key TEXT NOT NULL,
    design TEXT NOT NULL,
    method TEXT NOT NULL,
    seed INTEGER,
    realizations INTEGER,
    F1 REAL NOT NULL, F2 REAL NOT NULL, F3 REAL NOT NULL,
    F1_var REAL, F2_var REAL, F3_var REAL,
    rms TEXT NOT NULL,
    wall_time REAL NOT NULL,
    generation INTEGER,
    purpose TEXT NOT NULL,
    created REAL NOT NULL,
    UNIQUE (fidelity_id, design_key)
);
CREATE TABLE IF NOT EXISTS generations (
    generation INTEGER PRIMARY KEY,
    hypervolume REAL NOT NULL,
    front_size INTEGER NOT NULL,
    created REAL NOT NULL
);
COMMIT;
"""  # one transaction: a process killed while creating the archive leaves all tables or none


class ArchiveError(InputError):
    """An archive that does not belong to this study, or cannot be opened."""


def design_key(x: np.ndarray) -> str:
    """Exact, platform-independent key of a design vector: the hex of its float64 values."""
    return ",".join(float(v).hex() for v in np.asarray(x, dtype=float).ravel())


@dataclass(frozen=True)
class Record:
    """One archived evaluation."""

    design: np.ndarray
    objectives: np.ndarray  # (3,): F1, F2, F3 (means)
    variances: np.ndarray | None
    rms: dict
    method: str
    seed: int | None
    realizations: int | None
    wall_time: float
    generation: int | None
    purpose: str


class Archive:
    """SQLite archive of a study's evaluations (use as a context manager)."""

    def __init__(self, path: str | Path, *, signature: str, study_name: str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = _exclusive_lock(self.path.with_name(self.path.name + ".lock"))
        try:
            self.db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")
            self.db.executescript(_DDL)
        except sqlite3.DatabaseError as exc:
            raise ArchiveError("archive", str(self.path), f"a readable SQLite study archive ({exc})") from None
        self._claim(signature, study_name)
        self._fidelity_ids: dict[str, int] = {}

    @contextmanager
    def _transaction(self):
        """One write transaction. Rolled back on any exception, Ctrl-C included, but only while it
        is open: an interrupt that lands just after COMMIT must not raise "no transaction is active"
        and hide itself."""
        self.db.execute("BEGIN IMMEDIATE")
        try:
            yield
            self.db.execute("COMMIT")
        except BaseException:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            raise

    def _claim(self, signature: str, study_name: str) -> None:
        with self._transaction():
            rows = dict(self.db.execute("SELECT key, value FROM meta").fetchall())
            if not rows:
                self.db.executemany("INSERT INTO meta VALUES (?, ?)", [
                    ("schema_version", str(SCHEMA_VERSION)), ("signature", signature),
                    ("study", study_name), ("created", repr(time.time()))])
            elif rows.get("signature") != signature:
                raise ArchiveError("archive", str(self.path),
                                   "the archive of this same study configuration; the study file changed since "
                                   "it was written: use another --out folder, or --force to move it aside")
            elif int(rows.get("schema_version", -1)) != SCHEMA_VERSION:
                raise ArchiveError("archive schema", rows.get("schema_version"), f"version {SCHEMA_VERSION}")

    def __enter__(self) -> "Archive":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.db.close()
        self._lock.close()  # releases the lock (the kernel also releases it if the process dies)

    def fidelity_id(self, key: dict) -> int:
        text = json.dumps(key, sort_keys=True)
        if text not in self._fidelity_ids:
            self.db.execute("INSERT OR IGNORE INTO fidelities (key) VALUES (?)", (text,))
            (fid,) = self.db.execute("SELECT id FROM fidelities WHERE key = ?", (text,)).fetchone()
            self._fidelity_ids[text] = fid
        return self._fidelity_ids[text]

    def lookup(self, fidelity: dict, designs: np.ndarray) -> list[Record | None]:
        """Archived records of the designs at this fidelity (None where missing)."""
        fid = self.fidelity_id(fidelity)
        out: list[Record | None] = []
        for x in np.atleast_2d(designs):
            row = self.db.execute(
                "SELECT design, F1, F2, F3, F1_var, F2_var, F3_var, rms, method, seed, realizations, wall_time, "
                "generation, purpose FROM evaluations WHERE fidelity_id = ? AND design_key = ?",
                (fid, design_key(x))).fetchone()
            out.append(None if row is None else _record(row))
        return out

    def store(self, fidelity: dict, records: Sequence[Record]) -> None:
        """Store records in one transaction (existing keys are kept, never overwritten)."""
        fid = self.fidelity_id(fidelity)
        now = time.time()
        rows = []
        for r in records:
            var = r.variances if r.variances is not None else [None] * 3
            rows.append((fid, design_key(r.design), json.dumps([float(v) for v in r.design]), r.method, r.seed,
                         r.realizations, *map(float, r.objectives), *(None if v is None else float(v) for v in var),
                         json.dumps(r.rms), r.wall_time, r.generation, r.purpose, now))
        with self._transaction():
            self.db.executemany(
                "INSERT OR IGNORE INTO evaluations (fidelity_id, design_key, design, method, seed, realizations, "
                "F1, F2, F3, F1_var, F2_var, F3_var, rms, wall_time, generation, purpose, created) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)

    def record_generation(self, generation: int, hypervolume: float, front_size: int) -> None:
        self.db.execute("INSERT OR REPLACE INTO generations VALUES (?, ?, ?, ?)",
                        (generation, hypervolume, front_size, time.time()))

    def generations(self) -> list[tuple[int, float, int]]:
        return self.db.execute("SELECT generation, hypervolume, front_size FROM generations "
                               "ORDER BY generation").fetchall()

    def records(self, purpose: str | None = None) -> list[Record]:
        sql = ("SELECT design, F1, F2, F3, F1_var, F2_var, F3_var, rms, method, seed, realizations, wall_time, "
               "generation, purpose FROM evaluations")
        args: tuple = ()
        if purpose is not None:
            sql += " WHERE purpose = ?"
            args = (purpose,)
        return [_record(row) for row in self.db.execute(sql + " ORDER BY id", args)]

    def count(self, purpose: str | None = None) -> int:
        if purpose is None:
            return self.db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
        return self.db.execute("SELECT COUNT(*) FROM evaluations WHERE purpose = ?", (purpose,)).fetchone()[0]


def _exclusive_lock(path: Path):
    """Hold an exclusive ``flock`` on ``path`` or refuse: one process per study archive at a time.

    SQLite alone would serialise the writes safely, but two optimisers on one study would race
    over the same designs and interleave their generation records; the second is refused instead.
    """
    import fcntl
    fh = open(path, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.seek(0)
        holder = fh.read().strip() or "another process"
        fh.close()
        raise ArchiveError("archive", str(path.with_suffix("")),
                           f"a study folder that no other workbench process is using (held by pid {holder}); "
                           "wait for it to finish, or use another --out folder") from None
    fh.seek(0)
    fh.truncate()
    fh.write(str(os.getpid()))
    fh.flush()
    return fh


def _record(row: Iterable) -> Record:
    design, f1, f2, f3, v1, v2, v3, rms, method, seed, realizations, wall, generation, purpose = row
    var = None if v1 is None else np.array([v1, v2, v3])
    return Record(np.array(json.loads(design)), np.array([f1, f2, f3]), var, json.loads(rms), method, seed,
                  realizations, wall, generation, purpose)


def move_aside(folder: Path) -> Path:
    """Rename an existing study folder out of the way (``--force``); nothing is deleted."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    target = folder.with_name(f"{folder.name}.old-{stamp}-{os.getpid()}")
    folder.rename(target)
    return target
