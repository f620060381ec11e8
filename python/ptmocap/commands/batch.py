"""``ptmocap batch reprocess|label TAKES... [-o DIR]``: the single command over many takes, one
job per take, in parallel (docs/batch.md).

TAKES are folders (searched below for studio takes, take.ptmt, or for C3D/TRC/TSV files for
label), globs, list files (``@FILE`` or a .txt/.list file, one take a line, # comments) and
paths. Every take gets the options of ``ptmocap reprocess`` / ``ptmocap label`` given here, and
its output goes under ``-o DIR`` (the takes' folders below their common parent, e.g.
``DIR/day1/t3.c3d``) or beside it (``TAKE/reprocessed.c3d``, ``walk.labeled.c3d``).

Parallel: ``-j N`` processes on this machine (default: one per core), or under ``mpirun -np N``
(mpi4py) rank 0 schedules and the N-1 other ranks run the takes; either way a free worker takes
the next take. Resumable: the journal (``DIR/batch-<command>.json``) records every finished
take; a rerun skips those whose inputs and output did not change (size and mtime, or SHA-256
with ``--hash``) and redoes failed, interrupted or changed ones (``--force``: all). A take that
fails costs only itself; the summary gives its error and the exit status is 1.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from pathlib import Path

from ._args import whole_number

__all__ = ["register", "run"]

# The single command's own arguments the batch sets per take (or leaves unset) itself.
_PER_TAKE = {"take", "input", "output", "assignments", "quiet", "help", "func"}


_count = whole_number(0)


def _single_parser(name: str) -> argparse.ArgumentParser:
    module = importlib.import_module(f"ptmocap.commands.{name}")
    scratch = argparse.ArgumentParser(add_help=False)
    sub = scratch.add_subparsers()
    module.register(sub)
    return sub.choices[name]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("batch", help="reprocess or label many takes in parallel, resumably",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    bsub = p.add_subparsers(dest="batch_command", metavar="COMMAND", required=True)
    for name, what in (("reprocess", "studio takes (folders with take.ptmt)"),
                       ("label", "C3D/TRC/TSV takes")):
        q = bsub.add_parser(name, help=f"ptmocap {name} on many {what}",
                            description=f"ptmocap {name} on every take, in parallel; " + __doc__)
        q.add_argument("takes", nargs="+", metavar="TAKES",
                       help="folders, globs, list files (@FILE, .txt) or take paths")
        q.add_argument("-o", "--output-dir", help="write the outputs here (created if its "
                       "parent exists; default: beside each take)")
        q.add_argument("--format", choices=["c3d", "trc", "tsv"], default="c3d",
                       help="output file format (default c3d)")
        q.add_argument("-j", "--jobs", type=_count, default=0,
                       help="worker processes on this machine (default 0: one per core; "
                            "ignored under mpirun, where the ranks are the workers)")
        q.add_argument("--engine", choices=["auto", "pool", "mpi"], default="auto",
                       help="auto (default): MPI when started by mpirun with >1 rank, else "
                            "a process pool")
        q.add_argument("--journal", help="the resume journal (default: "
                       f"OUTPUT_DIR/batch-{name}.json, or in the takes' common folder)")
        q.add_argument("--hash", action="store_true", help="tell changed inputs by SHA-256 "
                       "instead of size and mtime")
        q.add_argument("--force", action="store_true", help="redo every take, finished or not")
        q.add_argument("--quiet", action="store_true", help="no progress bar")
        group = q.add_argument_group(f"ptmocap {name} options, given to every take")
        dests = []
        for action in _single_parser(name)._actions:
            if action.option_strings and action.dest not in _PER_TAKE:
                group._add_action(action)
                if action.dest not in dests:
                    dests.append(action.dest)
        q.set_defaults(func=run, command_options=dests)


def run(args: argparse.Namespace) -> int:
    from .. import batch as B

    command = args.batch_command
    options = {d: getattr(args, d) for d in args.command_options}
    MPI = comm = None
    if args.engine == "mpi" or (args.engine == "auto" and B.under_mpirun()):
        MPI = B.mpi_comm()
        comm = MPI.COMM_WORLD
        if comm.Get_size() == 1:
            comm = None  # one rank: it runs the takes itself
    if comm is not None and comm.Get_rank() != 0:
        # Wait for rank 0's plan (or its error, which it reports), then work, then its verdict.
        if comm.bcast(None, root=0) is not None:
            return 1
        B.mpi_work(comm)
        return int(comm.bcast(None, root=0))
    try:
        plan = _plan(B, command, options, args)
    except BaseException as e:
        if comm is not None:
            comm.bcast(str(e) or type(e).__name__, root=0)
        raise
    if comm is not None:
        comm.bcast(None, root=0)
    if comm is None:
        return _execute(B, command, options, args, plan, comm, MPI)
    try:
        code = _execute(B, command, options, args, plan, comm, MPI)
    except BaseException as e:  # the workers wait on rank 0: end the whole MPI job
        print(f"ptmocap batch {command}: error: {e or type(e).__name__}", file=sys.stderr)
        sys.stderr.flush()
        comm.Abort(1)
    comm.bcast(code, root=0)
    return code


def _plan(B, command, options, args):
    if command == "label":  # what ptmocap label itself checks before reading anything
        from ..label import check_labeler_options

        if options.get("option"):
            check_labeler_options(dict(options["option"]), "--option")
    elif options.get("label_option"):
        from ..label import check_labeler_options

        check_labeler_options(dict(options["label_option"]), "--label-option")
    for key in ("model", "config"):  # files every take reads: missing is no take's fault
        given = options.get(key)  # label's --model: one per subject of a scene
        for path in (given if isinstance(given, list) else [given] if given else []):
            if not Path(path).is_file():
                raise B.BatchError(f"{path}: no such file (--{key})")
    out_dir = None
    if args.output_dir:
        out_dir = Path(args.output_dir)
        if not out_dir.is_dir():
            if not out_dir.parent.is_dir():
                raise B.BatchError(f"{out_dir}: the output folder's parent {out_dir.parent} "
                                   "does not exist")
            out_dir.mkdir()
    takes = B.find_takes(command, args.takes, exclude=out_dir)
    jobs = B.plan_jobs(command, takes, options, args.output_dir, args.format)
    if args.journal:
        journal_path = Path(args.journal)
    elif out_dir is not None:
        journal_path = out_dir / f"batch-{command}.json"
    else:
        parents = [os.path.dirname(os.path.dirname(j.output)) if command == "reprocess"
                   else os.path.dirname(j.output) for j in jobs]
        journal_path = Path(os.path.commonpath(parents)) / f"batch-{command}.json"
    journal = B.Journal(journal_path, command, options, args.hash)
    return jobs, journal


def _execute(B, command, options, args, plan, comm, MPI) -> int:
    jobs, journal = plan
    results: dict[int, B.Result] = {}
    todo = []
    for job in jobs:
        rec = None if args.force else journal.finished(job)
        if rec is None:
            todo.append(job)
        else:
            results[job.index] = B.Result(job.index, "skipped", rec.get("frames"),
                                          rec.get("labeled_pct"), rec.get("estimated_pct"),
                                          rec.get("seconds"))
    for job in todo:  # its output folder (under -o) must exist before its worker writes
        Path(job.output).parent.mkdir(parents=True, exist_ok=True)
    inputs = {job.index: [B._fingerprint(p, journal.use_hash) for p in job.inputs] for job in todo}
    by_index = {job.index: job for job in jobs}
    if comm is not None:
        workers = comm.Get_size() - 1
        engine = "MPI rank" if workers == 1 else "MPI ranks"
    else:
        workers = min(B.default_workers(args.jobs), max(1, len(todo)))
        engine = "process" if workers == 1 else "processes"
    print(f"ptmocap batch {command}: {len(jobs)} takes, {len(jobs) - len(todo)} finished before, "
          f"{len(todo)} to run on {workers} {engine}; journal {journal.path}", flush=True)
    bar = B.progress(len(todo), args.quiet)
    failed = 0

    def on_result(r):
        nonlocal failed
        results[r.index] = r
        journal.record(by_index[r.index], r, inputs[r.index])
        failed += r.status == "failed"
        bar.update(1)
        if failed:
            bar.set_postfix(failed=failed)

    t0 = time.perf_counter()
    try:
        if comm is not None:
            B.mpi_coordinate(comm, MPI, command, options, todo, on_result)
        else:
            B.run_jobs(command, options, todo, workers, on_result)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    print(B.summary_table(jobs, results))
    done = sum(r.status == "done" for r in results.values())
    print(f"{len(jobs)} takes: {done} done, {len(jobs) - len(todo)} skipped (finished before), "
          f"{failed} failed; {wall:.1f} s wall on {workers} {engine}")
    sys.stdout.flush()
    return 1 if failed else 0
