"""Many takes, one job each: the engine of ``ptmocap batch reprocess|label`` (docs/batch.md).

A batch is a list of :class:`Job` (one take, its output, the files whose change redoes it). Jobs
run through one of three schedulers, all dynamic (a free worker takes the next job, so one slow
take holds up no other): in this process one after the other (``jobs=1``), a pool of forked
processes on this machine, or the ranks of an MPI job (``mpirun ... ptmocap batch``, mpi4py):
rank 0 schedules and keeps the journal, every other rank asks it for the next take.

The journal (a JSON file in the output folder, rewritten atomically after every take) records
each finished take with the size and mtime (or SHA-256) of its inputs and of its output; a rerun
skips a take whose record still matches and redoes a failed, interrupted or changed one. A take
that fails costs only itself: its one-line error goes into its record and the summary.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import glob
import hashlib
import importlib
import io
import json
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import cast

from .errors import PtmocapError

__all__ = ["Job", "Result", "BatchError", "find_takes", "plan_jobs", "Journal", "run_job",
           "run_jobs", "under_mpirun", "summary_table", "JOURNAL_VERSION"]

JOURNAL_VERSION = 1
# Input suffixes ``ptmocap label`` reads; a folder given to ``batch label`` is searched for them.
LABEL_SUFFIXES = (".c3d", ".trc", ".tsv")
# A file with one of these suffixes (or an argument ``@FILE``) is a list of takes, one a line.
LIST_SUFFIXES = (".txt", ".list", ".lst")
# Idle workers and the MPI coordinator poll for messages this often instead of blocking in MPI,
# whose blocking receive spins a core (Open MPI): on a shared machine it would starve the jobs.
_POLL_S = 0.005
_TAG_READY, _TAG_JOB = 1, 2


class BatchError(PtmocapError):
    """The batch itself cannot start: no take found, two takes writing one file, a bad journal."""


@dataclasses.dataclass
class Job:
    """One take to process. ``take``: what the single command gets as its input (a take folder or
    take.ptmt for reprocess, a C3D/TRC/TSV file for label); ``inputs``: the files it reads."""

    index: int
    name: str
    take: str
    output: str
    inputs: list[str]


@dataclasses.dataclass
class Result:
    """What one job did. ``status``: done, failed or skipped (finished in an earlier run)."""

    index: int
    status: str
    frames: int | None = None
    labeled_pct: float | None = None
    estimated_pct: float | None = None
    seconds: float | None = None
    error: str | None = None
    warnings: list[str] = dataclasses.field(default_factory=list)
    rank: int = 0


def under_mpirun() -> bool:
    """True when this process was started by an MPI launcher (Open MPI, MPICH/Hydra, PMIx)."""
    return any(k in os.environ for k in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"))


# ---------------------------------------------------------------------------------------------
# Finding takes, naming outputs

def _read_list(path: Path) -> list[str]:
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise BatchError(f"{path}: cannot read the list of takes ({e.strerror})") from None
    out = []
    for line in lines:
        line = line.split("#", 1)[0].strip()
        if line:  # relative to the list's folder
            out.append(line if os.path.isabs(line) else str(path.parent / line))
    return out


def _is_take_file(command: str, path: Path) -> bool:
    if command == "reprocess":
        return path.suffix == ".ptmt"
    return path.suffix.lower() in LABEL_SUFFIXES and ".labeled." not in path.name


def find_takes(command: str, args: Sequence[str], exclude: Path | None = None) -> list[str]:
    """The takes named by ``args``: folders (searched below for take.ptmt, or for C3D/TRC/TSV
    files for label), globs, list files (``@FILE`` or a .txt/.list file, one take a line) and
    plain paths. A plain path that does not exist stays a take: its job fails, naming it.
    Files under ``exclude`` (the output folder) are left out; duplicates are kept once."""
    found: list[str] = []

    def add(arg: str, depth: int = 0) -> None:
        p = Path(arg)
        if arg.startswith("@") or (p.suffix in LIST_SUFFIXES and p.is_file()):
            lp = Path(arg[1:]) if arg.startswith("@") else p
            if depth > 4:
                raise BatchError(f"{lp}: lists of takes nested too deep")
            for item in _read_list(lp):
                add(item, depth + 1)
        elif p.is_dir():
            if command == "reprocess" and (p / "take.ptmt").is_file():
                found.append(str(p))
                return
            pattern = "take.ptmt" if command == "reprocess" else "*"
            hits = sorted(q for q in p.rglob(pattern) if q.is_file() and _is_take_file(command, q))
            if exclude is not None:
                hits = [q for q in hits if not _below(q, exclude)]
            if not hits:
                what = "take (take.ptmt)" if command == "reprocess" else "C3D, TRC or TSV file"
                raise BatchError(f"{p}: no {what} in this folder or below")
            found.extend(str(q.parent if command == "reprocess" else q) for q in hits)
        elif not p.exists() and glob.has_magic(arg):
            matches = sorted(glob.glob(arg, recursive=True))
            if not matches:
                raise BatchError(f"{arg}: no take matches this pattern")
            for m in matches:
                add(m, depth)
        else:
            found.append(arg)

    for a in args:
        add(a)
    seen, out = set(), []
    for t in found:
        key = os.path.realpath(t)
        if key not in seen:
            seen.add(key)
            out.append(t)
    return out


def _below(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except ValueError:
        return False


def _take_inputs(command: str, take: Path, options: dict) -> list[Path]:
    """The files a take's job reads: a change in any of them redoes it."""
    if command == "label":  # --model once per subject of a scene
        models = options["model"]
        return [take, *(Path(m) for m in (models if isinstance(models, list) else [models]))]
    folder = take.parent if take.suffix == ".ptmt" else take
    files = [folder / "take.ptmt" if take.suffix != ".ptmt" else take,
             Path(options.get("config") or folder / "studio.yaml"),
             Path(options.get("model") or folder / "body.yaml")]
    if (folder / "command.json").exists():  # the label options the take was recorded with
        files.append(folder / "command.json")
    return files


def plan_jobs(command: str, takes: Sequence[str], options: dict, output_dir: str | None,
              fmt: str) -> list[Job]:
    """One Job per take. Outputs go under ``output_dir`` (the takes' folders relative to their
    common parent, e.g. ``day1/t3.c3d``) or, without it, beside each take (``TAKE/reprocessed.c3d``,
    ``walk.labeled.c3d``). Two takes that would write one file are an error before any work."""
    paths = [Path(os.path.abspath(t)) for t in takes]
    homes = [p.parent if (command == "reprocess" and p.suffix == ".ptmt") else p for p in paths]
    root = Path(os.path.commonpath([h.parent for h in homes])) if homes else Path.cwd()
    jobs: list[Job] = []
    owners: dict[str, str] = {}
    for i, (take, path, home) in enumerate(zip(takes, paths, homes)):
        if output_dir is None:
            out = (home / f"reprocessed.{fmt}" if command == "reprocess"
                   else home.with_name(f"{home.stem}.labeled.{fmt}"))
        else:
            rel = home.relative_to(root)
            stem = rel.stem if command == "label" else rel.name
            out = Path(os.path.abspath(output_dir)) / rel.parent / f"{stem}.{fmt}"
        if str(out) in owners:
            raise BatchError(f"{out}: both {owners[str(out)]} and {take} would write it; give them "
                             "different names or folders")
        owners[str(out)] = take
        name = os.path.relpath(home, root) if len(homes) > 1 else home.name
        jobs.append(Job(index=i, name=name, take=str(path), output=str(out),
                        inputs=[str(q) for q in _take_inputs(command, path, options)]))
    return jobs


# ---------------------------------------------------------------------------------------------
# The journal

def _fingerprint(path: str, use_hash: bool) -> list:
    """[path, size, mtime_ns] of a file, or [path, size, SHA-256] with ``use_hash`` (a copy
    or a touch then changes nothing); [path, None] if it is missing."""
    try:
        st = os.stat(path)
    except OSError:
        return [path, None]
    if not use_hash:
        return [path, st.st_size, st.st_mtime_ns]
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return [path, st.st_size, h.hexdigest()]


class Journal:
    """The record of a batch's finished takes, one JSON file rewritten atomically per take.

    ``{"version", "command", "options", "takes": {take: {status, inputs, output, output_file,
    frames, labeled_pct, estimated_pct, seconds, error}}}``; ``options`` are the single
    command's options: records made with other options are not reused."""

    def __init__(self, path: Path, command: str, options: dict, use_hash: bool):
        self.path, self.use_hash = path, use_hash
        self.command = command
        self.options = json.loads(json.dumps(options, sort_keys=True, default=str))
        self.takes: dict[str, dict] = {}
        if path.exists():
            try:
                data = json.loads(path.read_text())
                ok = isinstance(data, dict) and isinstance(data.get("takes"), dict)
            except (OSError, ValueError) as e:
                raise BatchError(f"{path}: not a batch journal ({e}); remove it to start "
                                 "afresh") from None
            if not ok or data.get("command") != command:
                raise BatchError(f"{path}: not a journal of ptmocap batch {command}; give "
                                 "another --journal or remove it")
            if data.get("version") == JOURNAL_VERSION and data.get("options") == self.options:
                self.takes = data["takes"]

    def finished(self, job: Job) -> dict | None:
        """The record of ``job`` if it finished and neither its inputs nor its output changed."""
        rec = self.takes.get(job.take)
        if not rec or rec.get("status") != "done" or rec.get("output") != job.output:
            return None
        if rec.get("inputs") != [_fingerprint(p, self.use_hash) for p in job.inputs]:
            return None
        if rec.get("output_file") != _fingerprint(job.output, self.use_hash):
            return None
        return rec

    def record(self, job: Job, result: Result, inputs: list) -> None:
        rec = {"status": result.status, "inputs": inputs, "output": job.output,
               "frames": result.frames, "labeled_pct": result.labeled_pct,
               "estimated_pct": result.estimated_pct, "seconds": result.seconds,
               "error": result.error}
        if result.status == "done":
            rec["output_file"] = _fingerprint(job.output, self.use_hash)
        self.takes[job.take] = rec
        self.save()

    def save(self) -> None:
        from .io.atomic import atomic_path

        data = {"version": JOURNAL_VERSION, "command": self.command, "options": self.options,
                "takes": self.takes}
        with atomic_path(self.path) as tmp:
            tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")


# ---------------------------------------------------------------------------------------------
# One job

def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def run_job(command: str, options: dict, job: Job) -> Result:
    """Runs the single command (``ptmocap reprocess`` or ``ptmocap label``) on one take in this
    process, its printed lines captured; never raises for the take's own failure."""
    module = importlib.import_module(f"ptmocap.commands.{command}")
    positional = "take" if command == "reprocess" else "input"
    ns = argparse.Namespace(**options, **{positional: job.take, "output": job.output})
    if command == "label":
        ns.assignments, ns.quiet = None, True
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    error = None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = int(module.run(ns) or 0)
        if code != 0:
            lines = err.getvalue().strip().splitlines()
            error = lines[-1] if lines else f"exit status {code}"
    except PtmocapError as e:
        error = str(e)
    except OSError as e:
        where = e.filename if e.filename is not None else ""
        error = f"{where}{': ' if where else ''}{e.strerror or e}"
    except Exception as e:  # a defect on this take: still one line, and the others go on
        error = f"{type(e).__name__}: {e}"
    seconds = time.perf_counter() - t0
    warnings = [_one_line(w) for w in err.getvalue().splitlines() if "warning" in w]
    if error is not None:
        error = _one_line(error)
        if job.take not in error and job.output not in error:
            error = f"{job.take}: {error}"
        return Result(job.index, "failed", seconds=seconds, error=error, warnings=warnings)
    frames, labeled, estimated = _output_stats(job.output)
    return Result(job.index, "done", frames, labeled, estimated, seconds, warnings=warnings)


def _output_stats(path: str) -> tuple[int, float, float]:
    """Frames, % of marker-frames labeled from a measured point, % estimated, of a written take."""
    import numpy as np

    from .io import read_take

    t = read_take(path)
    cells = max(1, t.num_frames * len(t.labels))
    est = t.estimated()
    labeled = np.sum(t.visible() & ~est)
    return t.num_frames, 100.0 * float(labeled) / cells, 100.0 * float(est.sum()) / cells


# ---------------------------------------------------------------------------------------------
# Schedulers

def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1


def _pool_worker(conn) -> None:
    """A pool process: runs the jobs its parent sends until it sends None. Ctrl-C is the
    parent's to handle (it ends the workers), not a traceback from every worker."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        msg = conn.recv()
        if msg is None:
            return
        conn.send(run_job(*msg))


def run_jobs(command: str, options: dict, jobs: Sequence[Job], workers: int,
             on_result: Callable[[Result], None]) -> None:
    """Runs ``jobs`` on ``workers`` forked processes (in this one if 1), each sent the next job
    when it returns its last; ``on_result`` is called here as each finishes. A process that
    dies (a crash in C++, killed) fails its own take only: a new process takes its place."""
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            on_result(run_job(command, options, job))
        return
    import multiprocessing
    from multiprocessing.connection import Connection, wait

    # fork: the workers inherit the parsed command and imports (`python -m ptmocap` has no
    # __main__ guard for spawn to re-import safely).
    ctx = multiprocessing.get_context("fork")
    pending = deque(jobs)
    busy: dict[Connection, tuple] = {}  # connection -> (process, job)

    def start():
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_pool_worker, args=(child,), daemon=True)
        proc.start()
        child.close()
        return parent, proc

    def hand(conn, proc) -> None:
        if pending:
            job = pending.popleft()
            conn.send((command, options, job))
            busy[conn] = (proc, job)
        else:
            conn.send(None)
            proc.join()
            conn.close()

    try:
        for _ in range(min(workers, len(jobs))):
            hand(*start())
        while busy:
            for ready in wait(list(busy)):
                conn = cast(Connection, ready)
                proc, job = busy.pop(conn)
                try:
                    result: Result = conn.recv()
                except EOFError:
                    proc.join()
                    conn.close()
                    on_result(Result(job.index, "failed", error=(
                        f"{job.take}: its worker process died (exit status {proc.exitcode})")))
                    if pending:
                        hand(*start())
                    continue
                on_result(result)
                hand(conn, proc)
    finally:
        for conn, (proc, _) in busy.items():
            proc.terminate()
            proc.join()
            conn.close()


def mpi_comm():
    """MPI.COMM_WORLD (mpi4py); BatchError if mpi4py is not installed."""
    try:
        from mpi4py import MPI
    except ImportError as e:
        raise BatchError(f"--engine mpi needs mpi4py ({e}); pip install mpi4py (with Open MPI: "
                         "apt-get install openmpi-bin libopenmpi-dev)") from None
    return MPI


def mpi_coordinate(comm, MPI, command: str, options: dict, jobs: Iterable[Job],
                   on_result: Callable[[Result], None]) -> None:
    """Rank 0: hands the next job to whichever worker rank asks, until none is left, then tells
    every worker to stop. A worker's request carries the result of its previous job."""
    pending = deque(jobs)
    active = comm.Get_size() - 1
    status = MPI.Status()
    while active:
        while not comm.Iprobe(source=MPI.ANY_SOURCE, tag=_TAG_READY, status=status):
            time.sleep(_POLL_S)
        src = status.Get_source()
        result = comm.recv(source=src, tag=_TAG_READY)
        if result is not None:
            on_result(result)
        if pending:
            comm.send((command, options, pending.popleft()), dest=src, tag=_TAG_JOB)
        else:
            comm.send(None, dest=src, tag=_TAG_JOB)
            active -= 1


def mpi_work(comm) -> None:
    """A worker rank: asks rank 0 for a job, runs it, sends the result with the next request."""
    result = None
    while True:
        comm.send(result, dest=0, tag=_TAG_READY)
        while not comm.Iprobe(source=0, tag=_TAG_JOB):
            time.sleep(_POLL_S)
        msg = comm.recv(source=0, tag=_TAG_JOB)
        if msg is None:
            return
        command, options, job = msg
        result = run_job(command, options, job)
        result.rank = comm.Get_rank()


# ---------------------------------------------------------------------------------------------
# The summary

def _fmt(v, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def summary_table(jobs: Sequence[Job], results: dict[int, Result]) -> str:
    """Take, status, frames, markers labeled %, estimated %, seconds; then each failure's error."""
    rows = [("take", "status", "frames", "labeled %", "estimated %", "seconds")]
    for job in jobs:
        r = results.get(job.index) or Result(job.index, "not run")
        rows.append((job.name, r.status, _fmt(r.frames, "d"), _fmt(r.labeled_pct, ".1f"),
                     _fmt(r.estimated_pct, ".1f"), _fmt(r.seconds, ".2f")))
    widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]))]
    lines = []
    for k, row in enumerate(rows):
        cells = [row[0].ljust(widths[0]), row[1].ljust(widths[1])]
        cells += [v.rjust(w) for v, w in zip(row[2:], widths[2:])]
        lines.append("  ".join(cells).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    for job in jobs:
        done = results.get(job.index)
        if done is not None:
            lines += [f"warning: {w}" for w in done.warnings]
            if done.error:
                lines.append(f"error: {done.error}")
    return "\n".join(lines)


def progress(total: int, quiet: bool):
    """A tqdm bar on stderr over the takes to run (tqdm is a dependency of ptmocap)."""
    from tqdm import tqdm

    return tqdm(total=total, unit="take", file=sys.stderr, disable=quiet or total == 0,
                desc="batch", dynamic_ncols=True)


def default_workers(requested: int) -> int:
    return requested if requested > 0 else _cores()
