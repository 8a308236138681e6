"""Plain Slurm job arrays for sites without Dask: per job, an `sbatch --array` script of its slices and a merge
job that depends on the whole array (`--dependency=afterok`), and one submit.sh for all jobs.

The slices use the driver's file names in the same work folder, so a driver run (or a second submit.sh) after
an interrupted array reuses the finished slices and resumes the others from their checkpoints.
"""
import os
import shlex
import stat

from .driver import write_json_atomic
from .slice_task import slice_paths


def _directives(args, name, cores, log):
    lines = [f"#SBATCH --job-name={name}", f"#SBATCH --cpus-per-task={cores}",
             f"#SBATCH --mem={args.slurm_memory}", f"#SBATCH --time={args.slurm_walltime}",
             f"#SBATCH --output={log}"]
    if args.slurm_queue:
        lines.append(f"#SBATCH --partition={args.slurm_queue}")
    if args.slurm_account:
        lines.append(f"#SBATCH --account={args.slurm_account}")
    lines += [f"#SBATCH {d}" for d in args.slurm_directive]
    return lines


def _write(path, lines):
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    os.chmod(tmp, os.stat(tmp).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    os.replace(tmp, path)


def _slices_script(job, rsmref, job_dir, args):
    q = shlex.quote
    stem = slice_paths(job_dir, 0, job.slices)["exr"][:-len("00000-of-00000.exr") - 1]
    argv = " ".join(q(a) for a in [rsmref] + job.reference_argv())
    return (["#!/bin/bash"] + _directives(args, f"rsmref-{job.name}", args.slurm_cores,
                                          os.path.join(job_dir, "slurm-slice-%a.out"))
            + [f"#SBATCH --array=0-{job.slices - 1}", "#SBATCH --requeue", *args.slurm_prologue,
               "# One slice of the job per array task; a requeued or rerun task resumes from its checkpoint.",
               "set -euo pipefail",
               "i=${SLURM_ARRAY_TASK_ID:?run this script with sbatch (or set SLURM_ARRAY_TASK_ID)}",
               f"part=$(printf '%s-%05d-of-%05d' {q(stem)} \"$i\" {job.slices})",
               '[ -f "$part.exr" ] && exit 0',
               f'exec {argv} --tile "$i/{job.slices}" --checkpoint "$part.ck" '
               '--threads "${SLURM_CPUS_PER_TASK:-0}" --quiet -o "$part.exr"'])


def _merge_script(job, rsmref, job_dir, args):
    q = shlex.quote
    parts = " ".join(q(slice_paths(job_dir, i, job.slices)["exr"]) for i in range(job.slices))
    return (["#!/bin/bash"] + _directives(args, f"rsmref-merge-{job.name}", 1, os.path.join(job_dir, "slurm-merge.out"))
            + [*args.slurm_prologue, "set -euo pipefail", f"mkdir -p {q(os.path.dirname(job.output))}",
               f"{q(rsmref)} merge {parts} -o {q(job.output)}"])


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
        _write(os.path.join(out_dir, f"{job.name}.merge.sbatch"), _merge_script(job, rsmref, job_dir, args))
        submit += [f'jid=$(sbatch --parsable "$here/{job.name}.slices.sbatch")',
                   f'sbatch --parsable --dependency=afterok:"${{jid%%;*}}" "$here/{job.name}.merge.sbatch"']
    _write(os.path.join(out_dir, "submit.sh"), submit)
