"""rsmref-dask: `rsmref reference` jobs as --tile slices on a Dask cluster (docs/distributed.md)."""
import argparse
import logging
import os
import shlex
import sys
import time

from . import joblist

SLICE_RESOURCE = "rsmref_slice"
_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _positive(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got '{text}'") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got '{text}'")
    return value


def _seconds(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds >= 0, got '{text}'") from None
    if not (value >= 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"expected seconds >= 0, got '{text}'")
    return value


NO_WORKER_TIMEOUT = 600         # seconds without a worker before the driver gives up
NO_WORKER_TIMEOUT_SLURM = 3600  # --slurm: the first workers may wait in the queue


def parse_args(argv):
    p = argparse.ArgumentParser(prog="rsmref-dask", description=__doc__,
                                epilog="Exit status: 0 every job merged (or was already), 1 a job failed (its "
                                       "pre-flight, a slice three times, or its merge), 2 bad arguments, a bad job "
                                       "list, no rsmref, or a cluster that cannot be started or reached.")
    p.add_argument("jobs", help="job list, JSON or YAML (docs/distributed.md)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--local", type=_positive, metavar="N",
                       help="a LocalCluster of N worker processes on this machine (default: one per core)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--slurm", action="store_true", help="Slurm jobs as workers (dask-jobqueue SLURMCluster)")
    where.add_argument("--sbatch-array", metavar="DIR",
                       help="do not run: write a plain `sbatch --array` script per job, a dependent merge job "
                            "and DIR/submit.sh")
    p.add_argument("--work-dir", metavar="DIR",
                   help="shared folder for slices, checkpoints and logs; every worker must see it at the same "
                        "path (default: beside the job list, JOBS minus its extension + '.work')")
    p.add_argument("--slices", type=_positive, default=8, help="slices per job when the job gives none (default 8)")
    p.add_argument("--slice-threads", type=int, metavar="T",
                   help="rsmref --threads of each slice (default: cores / N for --local, --slurm-cores for "
                        "--slurm, 0 = all cores of the worker's machine otherwise)")
    p.add_argument("--rsmref", metavar="PATH", help="the rsmref binary, same path on every worker "
                                                   "(default: $RSMREF_BINARY, else build/reference/rsmref)")
    p.add_argument("--summary", metavar="FILE", help="JSON summary (default: WORK/summary.json)")
    p.add_argument("--keep-slices", action="store_true", help="keep slice EXRs and checkpoints after a merge")
    p.add_argument("--no-worker-timeout", type=_seconds, metavar="S",
                   help=f"fail every unfinished job when the cluster has had no worker for S seconds while work "
                        f"waits (every worker died, or none started); 0 waits for ever (default "
                        f"{NO_WORKER_TIMEOUT}, with --slurm {NO_WORKER_TIMEOUT_SLURM})")
    p.add_argument("--min-workers", type=_positive, default=1, metavar="K",
                   help="submit no slice before K workers have joined (at most --no-worker-timeout S; then go on "
                        "with those there, and say so), so that a short job is spread over K workers instead of "
                        "the first to join (default 1)")
    bars = p.add_mutually_exclusive_group()
    bars.add_argument("--progress", dest="progress", action="store_true", default=None,
                      help="one progress bar per job on stderr (default: when stderr is a terminal)")
    bars.add_argument("--no-progress", dest="progress", action="store_false")
    p.add_argument("-v", "--verbose", action="store_true", help="Dask's own log messages too")
    s = p.add_argument_group("Slurm (--slurm; dask-jobqueue SLURMCluster, one worker process per Slurm job)")
    s.add_argument("--slurm-jobs", type=_positive, default=4, help="Slurm jobs to keep running (default 4)")
    s.add_argument("--slurm-cores", type=_positive, default=8, help="cores per Slurm job (default 8)")
    s.add_argument("--slurm-memory", default="16GB", help="memory per Slurm job (default 16GB)")
    s.add_argument("--slurm-walltime", default="02:00:00", help="time limit per Slurm job (default 02:00:00)")
    s.add_argument("--slurm-queue", help="partition (sbatch -p)")
    s.add_argument("--slurm-account", help="account (sbatch -A)")
    s.add_argument("--slurm-directive", action="append", default=[], metavar="LINE",
                   help="an extra sbatch option, e.g. --slurm-directive=--constraint=avx512 (repeatable)")
    s.add_argument("--slurm-prologue", action="append", default=[], metavar="CMD",
                   help="a shell line the job script runs before the worker, e.g. 'module load embree' (repeatable)")
    s.add_argument("--print-job-script", action="store_true",
                   help="print the Slurm job script dask-jobqueue would submit, and exit")
    return p.parse_args(argv)


class Refused(Exception):
    """Bad arguments, a bad job list or a missing rsmref: exit status 2 (the message is one line)."""


def _rsmref_binary(args):
    path = args.rsmref or os.environ.get("RSMREF_BINARY") or os.path.join(_ROOT, "build", "reference", "rsmref")
    path = os.path.abspath(path)
    if not (os.path.isfile(path) and os.access(path, os.X_OK)):
        raise Refused(f"{path}: no rsmref binary there (build it with scripts/build, or give --rsmref)")
    return path


def _check_sbatch_values(args, work_dir):
    """Values that go into #SBATCH lines: sbatch reads each line itself (no shell), so a newline would start a
    new line of the script and a double quote would end a quoted value: both are refused."""
    values = [("--work-dir", work_dir), ("--slurm-memory", args.slurm_memory),
              ("--slurm-walltime", args.slurm_walltime), ("--slurm-queue", args.slurm_queue),
              ("--slurm-account", args.slurm_account)] + [("--slurm-directive", d) for d in args.slurm_directive]
    for option, value in values:
        if value is not None and any(c in value for c in '"\n\r\0'):
            raise Refused(f"{option} {value!r}: a value for an #SBATCH line cannot hold a newline or a double quote")
    for line in args.slurm_prologue:
        if "\0" in line:
            raise Refused(f"--slurm-prologue {line!r}: holds a NUL byte")


def worker_python_path():
    """The job script's line that lets a worker import rsmref_dask (Dask sends the slice and merge functions by
    reference, module and name): this checkout's tools/ first on PYTHONPATH. It comes after --slurm-prologue, so a
    `module purge` there cannot undo it."""
    tools = os.path.join(_ROOT, "tools")
    return f"export PYTHONPATH={shlex.quote(tools)}${{PYTHONPATH:+:$PYTHONPATH}}"


def _slurm_cluster(args, work_dir):
    from dask_jobqueue import SLURMCluster
    return SLURMCluster(cores=args.slurm_cores, processes=1, memory=args.slurm_memory, walltime=args.slurm_walltime,
                        queue=args.slurm_queue, account=args.slurm_account,
                        job_extra_directives=args.slurm_directive,
                        job_script_prologue=args.slurm_prologue + [worker_python_path()],
                        # One slice at a time per Slurm job (the slice uses its cores through rsmref --threads).
                        worker_extra_args=["--resources", f"{SLICE_RESOURCE}=1"],
                        log_directory=os.path.join(work_dir, "slurm-logs"), python=sys.executable)


def _check_slurm_reachable():
    """squeue answers, or Refused: dask-jobqueue would otherwise fail to submit in the background and the driver
    wait for workers that never come."""
    import subprocess
    try:
        done = subprocess.run(["squeue", "--noheader", "--user", str(os.getuid()), "--format", "%i"],
                              stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60)
    except FileNotFoundError:
        raise Refused("--slurm: no squeue on PATH (run the driver where Slurm's commands are)") from None
    except subprocess.TimeoutExpired:
        raise Refused("--slurm: cannot reach Slurm: squeue did not answer in 60 s") from None
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines()
        raise Refused(f"--slurm: cannot reach Slurm: {lines[-1] if lines else f'squeue exited {done.returncode}'}")


def _cluster(args, work_dir):
    """(client, cluster or None, description, default slice threads, Dask resources a slice holds)."""
    import dask
    from distributed import Client, LocalCluster
    # A lost worker fails its slice at once (no silent rescheduling), so the driver counts every attempt itself;
    # a worker holds only the slice it runs, so a killed worker takes no queued slice with it.
    dask.config.set({"distributed.scheduler.allowed-failures": 0, "distributed.scheduler.worker-saturation": 1.0})
    if args.scheduler:
        return Client(args.scheduler, timeout=30), None, f"scheduler {args.scheduler}", 0, None
    if args.slurm:
        cluster = _slurm_cluster(args, work_dir)
        cluster.scale(jobs=args.slurm_jobs)
        return (Client(cluster), cluster, f"Slurm, {args.slurm_jobs} jobs of {args.slurm_cores} cores",
                args.slurm_cores, {SLICE_RESOURCE: 1})
    n = _local_workers(args)
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, memory_limit=0, dashboard_address=None)
    return Client(cluster), cluster, f"LocalCluster, {n} workers", max(1, (os.cpu_count() or 1) // n), None


def _wait_for_workers(client, wanted, timeout):
    """Block until `wanted` workers have joined, for at most `timeout` seconds (0: for ever); the workers there
    then. Fewer is said in one line and the run goes on with them (none at all is then the driver's no-worker
    timeout to report, counted from the start of this wait)."""
    if wanted <= 1:
        return wanted
    try:
        client.wait_for_workers(n_workers=wanted, timeout=timeout or None)
        return wanted
    except TimeoutError:
        have = len(client.scheduler_info().get("workers", {}))
        _log(f"warning: {have} of --min-workers {wanted} workers joined in {timeout:g} s; going on with "
             f"{have} (--no-worker-timeout S waits longer)")
        return have


def _log(message, bars=False):
    if bars:  # above the progress bars, not through them
        from tqdm import tqdm
        tqdm.write(f"rsmref-dask: {message}", file=sys.stderr)
    else:
        print(f"rsmref-dask: {message}", file=sys.stderr, flush=True)


def summary_table(summaries):
    """The run as a table for people: one row per job (the JSON summary has everything)."""
    rows = [("job", "status", "slices", "retries", "pairs", "rays", "CPU s", "wall s", "output")]
    for s in summaries:
        slices = s.get("slices", [])
        pairs = s.get("preflight", {}).get("pairs")
        rows.append((s.get("name", "?"), s.get("status", "?"), f"{sum(x.get('done', False) for x in slices)}/"
                     f"{len(slices)}", str(s.get("retries", 0)), "-" if pairs is None else f"{pairs:,}",
                     f"{s.get('raysCast', 0):,}", f"{s.get('cpuSeconds', 0):.1f}", f"{s.get('wallSeconds', 0):.1f}",
                     s.get("output", "")))
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    right = {2, 3, 4, 5, 6, 7}
    lines = ["  ".join(cell.rjust(w) if c in right else cell.ljust(w) for c, (cell, w) in
                       enumerate(zip(r, widths))).rstrip() for r in rows]
    failed = [f"{s['name']}: {s['error']['message']}" for s in summaries if s.get("error")]
    return "\n".join(lines + failed) + "\n"


def _local_workers(args):
    """The LocalCluster's worker processes: --local N, else one per core."""
    return args.local or os.cpu_count() or 1


def _check_min_workers(args):
    """--min-workers K above the workers the driver itself starts could only wait out --no-worker-timeout."""
    if args.sbatch_array or args.scheduler:
        return  # an existing scheduler's workers are not the driver's to count
    if args.slurm:
        most, what = args.slurm_jobs, f"--slurm-jobs {args.slurm_jobs}"
    else:
        most = _local_workers(args)
        what = f"--local {most}" if args.local else f"the default --local {most} (one per core)"
    if args.min_workers > most:
        raise Refused(f"--min-workers {args.min_workers} exceeds {what}: no more than {most} workers can join; "
                      f"ask for at most {most}, or for more workers")


def _prepare(args):
    """(rsmref, jobs, work dir, pre-flight per job) or Refused."""
    rsmref = _rsmref_binary(args)
    try:
        jobs = joblist.load_jobs(args.jobs, args.slices, joblist.reference_flags(rsmref))
    except joblist.JobListError as e:
        raise Refused(str(e)) from None
    work_dir = os.path.abspath(args.work_dir or os.path.splitext(os.path.abspath(args.jobs))[0] + ".work")
    if args.sbatch_array:
        _check_sbatch_values(args, work_dir)
    _check_min_workers(args)
    if args.slurm and args.print_job_script:
        return rsmref, jobs, work_dir, None
    if args.slurm:
        _check_slurm_reachable()
    from . import preflight
    checked = preflight.check_jobs(rsmref, jobs)
    try:
        joblist.check_paths(jobs, args.jobs, work_dir,
                            {k: c.info.get("inputs", []) for k, c in enumerate(checked) if c.info})
    except joblist.JobListError as e:
        raise Refused(str(e)) from None
    return rsmref, jobs, work_dir, checked


def main(argv=None):
    args = parse_args(argv)
    try:
        rsmref, jobs, work_dir, checked = _prepare(args)
    except Refused as e:
        print(f"rsmref-dask: {e}", file=sys.stderr)
        return 2
    if args.slurm and args.print_job_script:
        with _slurm_cluster(args, work_dir) as cluster:
            print(cluster.job_script())
        return 0
    bad = [(job, c.error) for job, c in zip(jobs, checked) if c.error]
    for job, error in bad:
        _log(f"{job.name}: pre-flight failed: {error}")
    os.makedirs(work_dir, exist_ok=True)
    if args.sbatch_array:
        if bad:
            _log("no scripts written: fix the jobs that failed their pre-flight")
            return 1
        from . import sbatch
        sbatch.write_scripts(jobs, rsmref, work_dir, os.path.abspath(args.sbatch_array), args)
        _log(f"wrote {args.sbatch_array}/submit.sh ({len(jobs)} jobs)")
        return 0
    if not args.verbose:  # a failed slice is reported by the driver; the workers' tracebacks say nothing more
        os.environ["DASK_LOGGING__DISTRIBUTED"] = "critical"
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
    from . import driver
    start = time.monotonic()
    try:
        client, cluster, where, default_threads, resources = _cluster(args, work_dir)
    except (OSError, TimeoutError) as e:
        print(f"rsmref-dask: cannot start or reach the cluster ({args.scheduler or 'local'}): {e}", file=sys.stderr)
        return 2
    try:
        threads = args.slice_threads if args.slice_threads is not None else default_threads
        progress = sys.stderr.isatty() if args.progress is None else args.progress
        no_worker_timeout = args.no_worker_timeout
        if no_worker_timeout is None:
            no_worker_timeout = NO_WORKER_TIMEOUT_SLURM if args.slurm else NO_WORKER_TIMEOUT
        waited_since = time.monotonic()
        joined = _wait_for_workers(client, args.min_workers, no_worker_timeout)
        d = driver.Driver(client, jobs, work_dir, rsmref, threads, progress, args.keep_slices,
                          lambda m: _log(m, progress), resources, [c.info or {"error": c.error} for c in checked],
                          no_worker_timeout)
        if joined == 0:
            d.no_worker_since = waited_since
        summaries = d.run()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    summary = {"cluster": where, "sliceThreads": threads, "workDir": work_dir,
               "wallSeconds": round(time.monotonic() - start, 3), "jobs": summaries}
    summary_path = os.path.abspath(args.summary or os.path.join(work_dir, "summary.json"))
    driver.write_json_atomic(summary_path, summary)
    sys.stdout.write(summary_table(summaries))
    sys.stdout.flush()
    failed = [s["name"] for s in summaries if s["status"] not in ("merged", "skipped")]
    _log(f"{len(summaries) - len(failed)} of {len(summaries)} jobs done"
         + (f"; failed: {', '.join(failed)}" if failed else "") + f"; summary in {summary_path}")
    return 1 if failed else 0
