"""The study archive: one SQLite file per study, every evaluation stored in a transaction.

An evaluation is keyed by the exact bits of its design vector and by its fidelity (what the
result depends on besides the design). Re-running a study looks every candidate up first, so
nothing is evaluated twice, and an interrupted study resumes where it stopped: the optimiser is
deterministic for a seed, and archived results are returned bit for bit (floats are stored as
8-byte IEEE values and as ``repr`` JSON), so the resumed run follows the same path.

Writes are batched per generation in one ``BEGIN IMMEDIATE`` transaction: a crash loses at most
the batch in flight, never a stored record, and SQLite's journal keeps the file consistent.

Damage is found, never used. Every archive is opened with SQLite's ``quick_check``; a damaged
one raises :class:`ArchiveDamaged` naming the file and the problem, and is not written to. Every
record carries a SHA-256 checksum of its payload, verified on every read, so a value changed on
disk (a flipped bit inside a row, which SQLite does not detect) is refused too.
:func:`salvage` copies every intact record into a fresh archive and moves the damaged file aside;
the study then resumes from what survived. A write that fails for lack of space raises
:class:`ArchiveFull` after the transaction rolled back: the archive stays consistent.
"""

from __future__ import annotations

import hashlib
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

SCHEMA_VERSION = 2  # 2: every record carries the checksum of its payload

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
    checksum TEXT NOT NULL,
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


class ArchiveDamaged(ArchiveError):
    """An archive whose file or records are damaged: nothing is read from it or written to it."""


class ArchiveFull(OSError):
    """A write that failed for lack of space; the transaction rolled back, the archive is consistent."""


_COLUMNS = ("fidelity_id, design_key, design, method, seed, realizations, F1, F2, F3, F1_var, F2_var, F3_var, rms, "
            "wall_time, generation, purpose")


def _checksum(row: Sequence) -> str:
    """SHA-256 of a record's payload (the columns of :data:`_COLUMNS`, in order, as JSON)."""
    return hashlib.sha256(json.dumps([None if v is None else v for v in row]).encode()).hexdigest()


def _damaged(path: Path, what: str) -> ArchiveDamaged:
    return ArchiveDamaged("archive", str(path), f"an undamaged archive; this one is damaged ({what}). Run "
                          f"'workbench archive salvage {path.parent}' to keep every intact record and resume")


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

    def __init__(self, path: str | Path | None, *, signature: str, study_name: str) -> None:
        """``path`` None: an archive in memory (``run_study(archive=None)``), with the same checks and
        the same transactions, that writes nothing and is gone when it is closed."""
        self._fidelity_ids: dict[str, int] = {}
        if path is None:
            self.path, self._lock = Path(":memory:"), _NoLock()
            self.db = sqlite3.connect(":memory:", isolation_level=None)
            self.db.executescript(_DDL)
            self._claim(signature, study_name)
            return
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = _exclusive_lock(self.path.with_name(self.path.name + ".lock"))
        existed = self.path.exists() and self.path.stat().st_size > 0
        try:
            self.db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            if existed:  # a damaged file is found before anything is written to it
                problems = [r[0] for r in self.db.execute("PRAGMA quick_check").fetchall()]
                if problems != ["ok"]:
                    self.db.close()
                    self._lock.close()
                    raise _damaged(self.path, "; ".join(problems[:2]))
            self.db.execute("PRAGMA journal_mode=WAL")
            self.db.execute("PRAGMA synchronous=FULL")
            self.db.executescript(_DDL)
            self._claim(signature, study_name)
        except sqlite3.DatabaseError as exc:
            self.db.close()
            self._lock.close()
            raise _damaged(self.path, str(exc)) from None

    @contextmanager
    def _transaction(self):
        """One write transaction. Rolled back on any exception, Ctrl-C included, but only while it
        is open: an interrupt that lands just after COMMIT must not raise "no transaction is active"
        and hide itself."""
        self.db.execute("BEGIN IMMEDIATE")
        try:
            yield
            self.db.execute("COMMIT")
        except BaseException as exc:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
            if isinstance(exc, sqlite3.OperationalError) and "full" in str(exc):
                raise ArchiveFull(28, f"the disk is full: {self.count()} evaluations are kept in {self.path}; "
                                      "free some space and run the same command again to resume") from None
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

    def _verified(self, rows) -> list[Record]:
        """Records of ``(id, *_COLUMNS, checksum)`` rows, each checked against its checksum."""
        out = []
        for row in rows:
            if _checksum(row[1:-1]) != row[-1]:
                raise _damaged(self.path, f"record {row[0]} fails its checksum: a value changed on disk")
            out.append(_record(row[3:-1]))
        return out

    def _select(self, where: str = "", args: tuple = ()) -> list[Record]:
        try:
            rows = self.db.execute(f"SELECT id, {_COLUMNS}, checksum FROM evaluations {where} ORDER BY id",
                                   args).fetchall()
        except sqlite3.DatabaseError as exc:
            raise _damaged(self.path, str(exc)) from None
        return self._verified(rows)

    def lookup(self, fidelity: dict, designs: np.ndarray) -> list[Record | None]:
        """Archived records of the designs at this fidelity (None where missing)."""
        fid = self.fidelity_id(fidelity)
        out: list[Record | None] = []
        for x in np.atleast_2d(designs):
            found = self._select("WHERE fidelity_id = ? AND design_key = ?", (fid, design_key(x)))
            out.append(found[0] if found else None)
        return out

    def store(self, fidelity: dict, records: Sequence[Record]) -> None:
        """Store records in one transaction (existing keys are kept, never overwritten)."""
        now = time.time()
        rows = []
        with self._transaction():
            fid = self.fidelity_id(fidelity)
            for r in records:
                var = r.variances if r.variances is not None else [None] * 3
                payload = (fid, design_key(r.design), json.dumps([float(v) for v in r.design]), r.method, r.seed,
                           r.realizations, *map(float, r.objectives),
                           *(None if v is None else float(v) for v in var), json.dumps(r.rms), float(r.wall_time),
                           r.generation, r.purpose)
                rows.append((*payload, now, _checksum(payload)))
            self.db.executemany(
                f"INSERT OR IGNORE INTO evaluations ({_COLUMNS}, created, checksum) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", rows)

    def meta(self, key: str) -> str | None:
        """A value of the archive's meta table (None if absent)."""
        row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return None if row is None else row[0]

    def set_meta(self, key: str, value: str) -> None:
        """Store a value in the meta table once (a later call with another value is refused)."""
        with self._transaction():
            old = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
            if old is None:
                self.db.execute("INSERT INTO meta VALUES (?, ?)", (key, value))
            elif old[0] != value:
                raise ArchiveError(f"archive meta {key}", value, f"the stored value {old[0]!r}")

    def record_generation(self, generation: int, hypervolume: float, front_size: int) -> None:
        self.db.execute("INSERT OR REPLACE INTO generations VALUES (?, ?, ?, ?)",
                        (generation, hypervolume, front_size, time.time()))

    def generations(self) -> list[tuple[int, float, int]]:
        return self.db.execute("SELECT generation, hypervolume, front_size FROM generations "
                               "ORDER BY generation").fetchall()

    def records(self, purpose: str | None = None) -> list[Record]:
        """Every archived record (of one ``purpose``), each verified against its checksum."""
        if purpose is None:
            return self._select()
        return self._select("WHERE purpose = ?", (purpose,))

    def count(self, purpose: str | None = None) -> int:
        if purpose is None:
            return self.db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
        return self.db.execute("SELECT COUNT(*) FROM evaluations WHERE purpose = ?", (purpose,)).fetchone()[0]


class _NoLock:
    """The lock of an archive in memory: no other process can reach it."""

    def close(self) -> None:
        pass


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
    """A record of the columns of :data:`_COLUMNS` from ``design`` on."""
    design, method, seed, realizations, f1, f2, f3, v1, v2, v3, rms, wall, generation, purpose = row
    var = None if v1 is None else np.array([v1, v2, v3])
    return Record(np.array(json.loads(design)), np.array([f1, f2, f3]), var, json.loads(rms), method, seed,
                  realizations, wall, generation, purpose)


def check(folder: str | Path) -> dict:
    """Integrity of a study folder's archive: SQLite's check and every record's checksum."""
    path = Path(folder) / "archive.sqlite"
    if not path.exists():
        raise ArchiveError("STUDY_OUT_DIR", str(folder), "a study folder with an archive.sqlite")
    report = {"archive": str(path), "sqlite": "unreadable", "records": 0, "intact": 0, "damaged": []}
    try:
        db, report["read_only"] = _open_for_check(path)
        report["sqlite"] = "; ".join(r[0] for r in db.execute("PRAGMA integrity_check").fetchall()[:3])
        rows = _readable_rows(db)
        db.close()
    except sqlite3.DatabaseError as exc:
        report["sqlite"] = str(exc)
        return report
    report["records"] = len(rows)
    for row in rows:
        if _checksum(row[1:-2]) == row[-1]:
            report["intact"] += 1
        else:
            report["damaged"].append(row[0])
    return report


def _open_for_check(path: Path) -> tuple[sqlite3.Connection, bool]:
    """The archive opened read-only, and whether its folder is read-only. A reader of a WAL archive makes
    its -shm file beside it; in a read-only folder it cannot ("unable to open database file"). With no
    write-ahead log left (a finished study's), the file alone is the archive: it is read immutable."""
    db = None
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        db.execute("SELECT count(*) FROM sqlite_master").fetchone()
        return db, False
    except sqlite3.OperationalError as exc:
        if db is not None:
            db.close()
        if "unable to open" not in str(exc):
            raise
    wal = Path(f"{path}-wal")
    if wal.exists() and wal.stat().st_size:
        raise ArchiveError("STUDY_OUT_DIR", str(path.parent), "a writable folder: its archive's write-ahead log "
                           f"({wal.name}) holds records not yet in the file, and SQLite cannot read them here")
    return sqlite3.connect(f"file:{path}?mode=ro&immutable=1", uri=True), True


def _readable_rows(db) -> list[tuple]:
    """Every evaluation row that SQLite can still read, one by one (a damaged page loses its rows only)."""
    try:
        ids = [r[0] for r in db.execute("SELECT id FROM evaluations ORDER BY id")]
    except sqlite3.DatabaseError:
        try:
            (top,) = db.execute("SELECT MAX(id) FROM evaluations").fetchone()
        except sqlite3.DatabaseError:
            top = 100_000
        ids = range(1, (top or 0) + 1)
    rows = []
    for i in ids:
        try:
            row = db.execute(f"SELECT id, {_COLUMNS}, created, checksum FROM evaluations WHERE id = ?",
                             (i,)).fetchone()
        except sqlite3.DatabaseError:
            continue
        if row is not None:
            rows.append(row)
    return rows


def salvage(folder: str | Path) -> dict:
    """Copy every intact record of a damaged archive into a fresh one; move the damaged file aside. A sound
    archive (SQLite's integrity check and every record's checksum pass) is left as it is (``sound``).

    The study's identity (its signature) and the fidelities must still be readable; records that
    SQLite cannot read or that fail their checksum are left behind. Returns what was kept.
    """
    folder = Path(folder)
    path = folder / "archive.sqlite"
    if not path.exists():
        raise ArchiveError("STUDY_OUT_DIR", str(folder), "a study folder with an archive.sqlite")
    lock = _exclusive_lock(path.with_name(path.name + ".lock"))
    try:
        try:
            old = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
            meta = dict(old.execute("SELECT key, value FROM meta").fetchall())
            fidelities = old.execute("SELECT id, key FROM fidelities").fetchall()
        except sqlite3.DatabaseError as exc:
            raise ArchiveError("archive", str(path), f"an archive whose study record is readable ({exc}); nothing "
                               "can be salvaged: move the folder aside and run the study again") from None
        if "signature" not in meta:
            raise ArchiveError("archive", str(path), "an archive with its study signature; nothing can be salvaged")
        rows = _readable_rows(old)
        sound = [r[0] for r in old.execute("PRAGMA integrity_check").fetchall()] == ["ok"]
        old.close()
        intact = [r for r in rows if _checksum(r[1:-2]) == r[-1]]
        if sound and len(intact) == len(rows):  # nothing to salvage: the archive is left as it is
            return {"archive": str(path), "kept": len(intact), "lost": 0, "damaged_file": None, "sound": True}
        fresh = path.with_name("archive.sqlite.salvaged")
        fresh.unlink(missing_ok=True)
        db = sqlite3.connect(fresh, isolation_level=None)
        db.executescript(_DDL)
        db.execute("BEGIN IMMEDIATE")
        db.executemany("INSERT INTO meta VALUES (?, ?)", list(meta.items()))
        db.executemany("INSERT INTO fidelities (id, key) VALUES (?, ?)", fidelities)
        db.executemany(f"INSERT OR IGNORE INTO evaluations (id, {_COLUMNS}, created, checksum) VALUES "
                       f"({', '.join('?' * 19)})", intact)
        db.execute("COMMIT")
        db.close()
        aside = path.with_name(f"archive.sqlite.damaged-{time.strftime('%Y%m%d-%H%M%S')}")
        for suffix in ("-wal", "-shm"):  # the damaged file's journal goes with it
            journal = path.with_name(path.name + suffix)
            if journal.exists():
                journal.rename(aside.with_name(aside.name + suffix))
        path.rename(aside)
        fresh.rename(path)
    finally:
        lock.close()
    return {"archive": str(path), "kept": len(intact), "lost": len(rows) - len(intact), "damaged_file": str(aside),
            "sound": False}


def move_aside(folder: Path) -> Path:
    """Rename an existing study folder out of the way (``--force``); nothing is deleted. A folder whose archive
    another process holds is refused, as opening its archive would be: the lock is taken first and held
    while the folder is renamed, so no running study loses its folder."""
    lock = _exclusive_lock(folder / "archive.sqlite.lock") if folder.is_dir() else None
    try:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        target = folder.with_name(f"{folder.name}.old-{stamp}-{os.getpid()}")
        folder.rename(target)
    finally:
        if lock is not None:
            lock.close()
    return target


def stored_signature(path: Path) -> str | None:
    """The study signature an archive file was claimed with, read without writing; None for a missing,
    empty or unreadable file."""
    if not path.is_file() or path.stat().st_size == 0:
        return None
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        try:
            row = db.execute("SELECT value FROM meta WHERE key = 'signature'").fetchone()
        finally:
            db.close()
    except sqlite3.DatabaseError:
        return None
    return None if row is None else row[0]
