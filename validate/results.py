"""The results store: one JSONL file per run under reports/runs/, indexed by SQLite.

Each line is one row (a `run` result, a convergence study, a work-precision point or a
stability scan) with `run_id`, `kind` and `started` added. The SQLite index is a cache: it
is rebuilt from the JSONL files whenever it is missing. Files are written atomically.
"""
from __future__ import annotations

import json
import os
import sqlite3
import tempfile
import time
from pathlib import Path

from .cases import ROOT

DEFAULT = Path(os.environ.get("PARTIVAL_STORE", ROOT / "reports" / "runs"))
SCHEMA = """CREATE TABLE IF NOT EXISTS rows (run_id TEXT, kind TEXT, started TEXT, case_id TEXT,
engine TEXT, name TEXT, status TEXT, file TEXT, line INTEGER)"""


def atomic_write(path: Path, data: str | bytes):
    """Write to a temporary file beside `path`, then rename over it: never half-written."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def _status(row):
    if "status" in row:
        return row["status"]
    return "pass" if row.get("passed") else "fail"


_last_ns = 0


def _clock_ns() -> int:
    """Wall-clock nanoseconds, strictly increasing within this process (run ids order the runs)."""
    global _last_ns
    _last_ns = max(time.time_ns(), _last_ns + 1)
    return _last_ns


class Store:
    def __init__(self, root: Path | str | None = None):
        self.root = Path(root or os.environ.get("PARTIVAL_STORE") or DEFAULT)
        self.db = self.root / "index.sqlite"

    def unusable(self) -> str | None:
        """Why rows could not be written here (checked before anything runs), or None."""
        try:
            self.root.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            return f"{self.root} exists and is not a folder"
        except OSError as e:
            return f"cannot create the results store {self.root}: {e.strerror}"
        if not self.root.is_dir():
            return f"{self.root} is not a folder"
        try:
            fd, probe = tempfile.mkstemp(dir=self.root, prefix=".probe.")
            try:
                os.write(fd, b"partival")
                os.fsync(fd)
            finally:
                os.close(fd)
                os.unlink(probe)
        except OSError as e:
            return f"cannot write to the results store {self.root}: {e.strerror}"
        return None

    def record(self, rows: list[dict], command: str) -> str:
        """Store a run's rows (each with a `kind`); returns the run id."""
        ns = _clock_ns()
        started = time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(ns // 10**9))
        # sortable: UTC second, then nanoseconds within it (one reading of the clock: two readings
        # straddling a second put a later run before an earlier one), then the process
        run_id = f"{started.replace(':', '')}.{ns % 10**9:09d}-{os.getpid()}"
        lines = [json.dumps(dict(r, run_id=run_id, started=started, command=command), default=float)
                 for r in rows]
        path = self.root / f"{run_id}.jsonl"
        atomic_write(path, "".join(line + "\n" for line in lines))
        self._index(path, lines)
        return run_id

    def _connect(self):
        fresh = not self.db.exists()
        self.root.mkdir(parents=True, exist_ok=True)
        try:
            con = sqlite3.connect(self.db)
            con.execute(SCHEMA)
        except sqlite3.DatabaseError:  # a corrupt cache: the JSONL files are the truth
            con = self._replace_index()
            fresh = True
        if fresh:
            self.rebuild(con)
        return con

    def _replace_index(self):
        """Move a corrupt index aside (index.sqlite.corrupt) and start an empty one."""
        os.replace(self.db, self.db.with_name(self.db.name + ".corrupt"))
        con = sqlite3.connect(self.db)
        con.execute(SCHEMA)
        return con

    def rebuild(self, con=None):
        """Re-create the index from every JSONL file (the files are the truth)."""
        own = con is None
        con = con or sqlite3.connect(self.db)
        con.execute(SCHEMA)
        con.execute("DELETE FROM rows")
        for path in sorted(self.root.glob("*.jsonl")):
            self._insert(con, path, path.read_text().splitlines())
        con.commit()
        if own:
            con.close()

    def _insert(self, con, path, lines):
        for n, line in enumerate(lines):
            if not line.strip():
                continue
            r = json.loads(line)
            con.execute("INSERT INTO rows VALUES (?,?,?,?,?,?,?,?,?)",
                        (r["run_id"], r["kind"], r["started"], r.get("case"), r.get("engine"),
                         r.get("name") or r.get("series"), _status(r), path.name, n))

    def _index(self, path, lines):
        con = self._connect()
        if not con.execute("SELECT 1 FROM rows WHERE file = ? LIMIT 1", (path.name,)).fetchone():
            self._insert(con, path, lines)
        con.commit()
        con.close()

    def previous(self, row: dict, before_run: str) -> dict | None:
        """The same (kind, case, engine, name) in the latest run before `before_run`."""
        con = self._connect()
        hit = con.execute(
            "SELECT file, line FROM rows WHERE kind = ? AND case_id IS ? AND engine IS ? AND name IS ?"
            " AND run_id < ? ORDER BY run_id DESC LIMIT 1",
            (row["kind"], row.get("case"), row.get("engine"), row.get("name") or row.get("series"),
             before_run)).fetchone()
        con.close()
        if not hit:
            return None
        return json.loads((self.root / hit[0]).read_text().splitlines()[hit[1]])

    def runs(self) -> list[str]:
        con = self._connect()
        out = [r[0] for r in con.execute("SELECT DISTINCT run_id FROM rows ORDER BY run_id")]
        con.close()
        return out
