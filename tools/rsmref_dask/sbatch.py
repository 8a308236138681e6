"""Plain Slurm job arrays for sites without Dask: per job, an `sbatch --array` script of its slices and a merge
job that depends on the whole array (`--dependency=afterok`), and one submit.sh for all jobs.

The slices use the driver's file names in the same work folder, so a driver run (or a second submit.sh) after
an interrupted array reuses the finished slices and resumes the others from their checkpoints.
"""
import os
import shlex
import stat

from .driver import write_json_atomic, write_parts_file
from .slice_task import slice_paths


def directive(option, value):
    """One #SBATCH line. sbatch reads these itself, not through a shell: it splits at white space outside double
    quotes and drops the quotes, so every value is double-quoted (the driver refuses values holding a double quote
    or a newline: cli._check_sbatch_values)."""
    return f'#SBATCH {option}="{value}"'


def _slurm_path(folder, name):
    """A file name for #SBATCH --output: Slurm expands %-patterns there (%a, %j), so the folder's own % doubles."""
    return os.path.join(folder.replace("%", "%%"), name)


def _directives(args, name, cores, log):
    lines = [directive("--job-name", name), directive("--cpus-per-task", cores),
             directive("--mem", args.slurm_memory), directive("--time", args.slurm_walltime),
             directive("--output", log)]
    if args.slurm_queue:
        lines.append(directive("--partition", args.slurm_queue))
    if args.slurm_account:
        lines.append(directive("--account", args.slurm_account))
    lines += [f"#SBATCH {d}" for d in args.slurm_directive]  # given whole, as sbatch options
    return lines


def _write(path, lines):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    os.chmod(tmp, os.stat(tmp).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    os.replace(tmp, path)


def _slice_stem(job, job_dir):
    """WORK/JOB/slice: each slice is STEM-%05d-of-%05d.exr (the driver's names, slice_paths)."""
    return slice_paths(job_dir, 0, job.slices)["exr"][:-len("00000-of-00000.exr") - 1]


def _slices_script(job, rsmref, job_dir, args):
    q = shlex.quote
    stem = _slice_stem(job, job_dir)
    argv = " ".join(q(a) for a in [rsmref] + job.reference_argv())
    return (["#!/bin/bash"] + _directives(args, f"rsmref-{job.name}", args.slurm_cores,
                                          _slurm_path(job_dir, "slurm-slice-%a.out"))
            + [directive("--array", f"0-{job.slices - 1}"), "#SBATCH --requeue", directive("--open-mode", "append"),
               *args.slurm_prologue,
               "# One slice of the job per array task; a requeued or rerun task resumes from its checkpoint.",
               "set -euo pipefail",
               "i=${SLURM_ARRAY_TASK_ID:?run this script with sbatch (or set SLURM_ARRAY_TASK_ID)}",
               f"part=$(printf '%s-%05d-of-%05d' {q(stem)} \"$i\" {q(str(job.slices))})",
               '[ -f "$part.exr" ] && exit 0',
               f'exec {argv} --tile "$i/"{q(str(job.slices))} --checkpoint "$part.ck" '
               '--threads "${SLURM_CPUS_PER_TASK:-0}" -o "$part.exr"'])  # its log says what a retry resumed


def _merge_script(job, rsmref, job_dir, args, parts_file):
    q = shlex.quote
    n = q(str(job.slices))
    # A slice whose array task failed: one line naming every missing slice and what to do, before rsmref merge.
    missing = [f"missing=''",
               f"for ((i = 0; i < {n}; i++)); do",
               f"  part=$(printf '%s-%05d-of-%05d.exr' {q(_slice_stem(job, job_dir))} \"$i\" {n})",
               '  [ -f "$part" ] || missing+="${missing:+, }$i ($part)"',
               "done",
               f'[ -z "$missing" ] || {{ echo "rsmref-merge {job.name}: slices missing of {job.slices}: $missing; '
               f'their array tasks did not finish (slurm-slice-I.out beside them says why): run submit.sh again '
               f'(finished slices exit at once), then this merge" >&2; exit 1; }}']
    return (["#!/bin/bash"] + _directives(args, f"rsmref-merge-{job.name}", 1, _slurm_path(job_dir, "slurm-merge.out"))
            + [*args.slurm_prologue, "set -euo pipefail", *missing, f"mkdir -p {q(os.path.dirname(job.output))}",
               f"{q(rsmref)} merge --parts-from {q(parts_file)} -o {q(job.output)}"])


def write_scripts(jobs, rsmref, work_dir, out_dir, args):
    os.makedirs(out_dir, exist_ok=True)
    submit = ["#!/bin/bash", "# Submits every job's slice array and its merge, which waits for the whole array.",
              "set -euo pipefail", 'here=$(cd "$(dirname "$0")" && pwd)']
    for job in jobs:
        job_dir = os.path.join(work_dir, job.name)
        os.makedirs(job_dir, exist_ok=True)
        write_json_atomic(os.path.join(job_dir, "job.json"), {"identity": job.identity(),
                                                             "argv": job.reference_argv(), "output": job.output})
        _write(os.path.join(out_dir, f"{job.name}.slices.sbatch"), _slices_script(job, rsmref, job_dir, args))
        parts_file = os.path.join(job_dir, "parts.txt")
        write_parts_file(parts_file, [slice_paths(job_dir, i, job.slices)["exr"] for i in range(job.slices)])
        _write(os.path.join(out_dir, f"{job.name}.merge.sbatch"), _merge_script(job, rsmref, job_dir, args, parts_file))
        q = shlex.quote
        submit += [f'jid=$(sbatch --parsable "$here"/{q(job.name + ".slices.sbatch")})',
                   f'sbatch --parsable --dependency=afterok:"${{jid%%;*}}" "$here"/{q(job.name + ".merge.sbatch")}']
    _write(os.path.join(out_dir, "submit.sh"), submit)
