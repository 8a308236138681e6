"""The job list: `rsmref reference` command lines to render, from a JSON or YAML file.

    jobs:                                  # or the list alone, as the whole file
      - name: cornell-256                  # optional: the output's stem; letters, digits, . _ -
        scene: ../data/cornell-box         # optional (rsmref's default scene otherwise)
        setup: views/a.json                # optional: --setup
        args: [--rsm-size, 256]            # other `rsmref reference` flags (a list, or one string)
        output: out/cornell-256.exr        # required
        slices: 16                         # optional (the driver's --slices otherwise)
      - command: rsmref reference ../data/leak-wall --rsm-size 64 -o out/leak.exr

Relative paths are taken from the job list's folder. Which flags take a value comes from rsmref itself
(`rsmref reference --help-json`, reference_flags), so the parser follows rsmref's options as they change. The driver
owns --tile, --checkpoint, --threads and --dry-run; --points renders no image and cannot be sliced: all are refused.
Outputs that are (after symlinks) an input of any job, the job list, inside the work folder, or another job's
output are refused by check_paths before anything runs.
"""
import hashlib
import json
import os
import re
import shlex
import subprocess
import urllib.parse

_OWNED = {"--tile": "the driver slices every job itself",
          "--checkpoint": "the driver gives every slice its own checkpoint",
          "--threads": "set the driver's --slice-threads",
          "--points": "an irradiance-meter run renders no image to slice",
          "--dry-run": "the driver runs it itself, as the pre-flight check",
          "-h": "not a render", "--help": "not a render", "--help-json": "not a render"}
_NAME = re.compile(r"^[A-Za-z0-9._-]{1,100}$")


class JobListError(Exception):
    pass


def reference_flags(rsmref):
    """{flag name: takes a value} of `rsmref reference`, from `rsmref reference --help-json`."""
    try:
        done = subprocess.run([rsmref, "reference", "--help-json"], stdin=subprocess.DEVNULL, capture_output=True,
                              text=True, timeout=60)
        table = json.loads(done.stdout) if done.returncode == 0 else None
    except (OSError, ValueError, subprocess.TimeoutExpired):
        table = None
    if not isinstance(table, dict) or not isinstance(table.get("options"), list):
        raise JobListError(f"{rsmref}: does not print its option table (`rsmref reference --help-json`); "
                           "an older build? rebuild it with scripts/build")
    return {name: bool(o.get("takesValue")) for o in table["options"] for name in o.get("names", [])}


class Job:
    """One reference render: rsmref flags (without scene, setup and output) and absolute paths."""

    def __init__(self, name, scene, setup, flags, output, slices):
        self.name, self.scene, self.setup, self.flags = name, scene, setup, flags
        self.output, self.slices = output, slices

    def reference_argv(self):
        """`rsmref reference` arguments without -o, --tile and --checkpoint."""
        argv = ["reference"] + ([self.scene] if self.scene else [])
        if self.setup:
            argv += ["--setup", self.setup]
        return argv + self.flags

    def identity(self):
        """What makes two runs of this job the same render: the flags, the slice count and the scene's and setup
        file's content (not their path spelling, so a rerun from another mount point reuses finished slices)."""
        return {"flags": self.flags, "slices": self.slices,
                "scene": scene_digest(self.scene) if self.scene else "rsmref's default scene",
                "setup": file_digest(self.setup) if self.setup else None}


def _load(path):
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise JobListError(f"{path}: cannot read the job list: {e.strerror}") from None
    if path.endswith((".yaml", ".yml")):
        import yaml
        try:
            return yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise JobListError(f"{path}: not valid YAML: {str(e).splitlines()[0]}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise JobListError(f"{path}: not valid JSON: {e}") from None


def _split_command(where, command):
    tokens = shlex.split(command) if isinstance(command, str) else list(command)
    if not all(isinstance(t, str) for t in tokens):
        raise JobListError(f"{where}: 'command' must be a string or a list of strings")
    if tokens and os.path.basename(tokens[0]) == "rsmref":
        tokens = tokens[1:]
    if not tokens or tokens[0] != "reference":
        raise JobListError(f"{where}: 'command' must be an `rsmref reference ...` command line")
    return tokens[1:]


def _parse_tokens(where, tokens, flags_table):
    """Splits `rsmref reference` arguments into (scene, setup, output, other flags), as rsmref's parser would:
    flags_table (reference_flags) says which flags take a value."""
    scene = setup = output = None
    flags, i = [], 0
    while i < len(tokens):
        t = tokens[i]
        i += 1
        if not t.startswith("-") or t == "-":
            if scene is not None:
                raise JobListError(f"{where}: two scenes given ('{scene}' and '{t}')")
            scene = t
            continue
        if t.startswith("--"):
            name, has_eq, value = t.partition("=")
        elif len(t) > 2 and flags_table.get(t[:2]):  # -oFILE
            name, has_eq, value = t[:2], True, t[2:]
        else:
            name, has_eq, value = t, False, None
        if name in _OWNED:
            raise JobListError(f"{where}: {name} is not allowed in a job ({_OWNED[name]})")
        if name not in flags_table:
            raise JobListError(f"{where}: {name} is not an option of `rsmref reference` (its --help lists them)")
        if not flags_table[name]:
            if has_eq:
                raise JobListError(f"{where}: {name} takes no value")
            flags.append(name)
            continue
        if not has_eq:
            if i >= len(tokens):
                raise JobListError(f"{where}: {name} needs a value")
            value = tokens[i]
            i += 1
        if name in ("-o", "--output"):
            output = value
        elif name == "--setup":
            setup = value
        else:
            flags += [name, value]
    return scene, setup, output, flags


def _job_from_entry(where, entry, base, default_slices, flags_table):
    if not isinstance(entry, dict):
        raise JobListError(f"{where}: a job is a mapping (scene, setup, args, output, slices, name) or has 'command'")
    known = {"name", "scene", "setup", "args", "output", "slices", "command"}
    unknown = sorted(set(entry) - known)
    if unknown:
        raise JobListError(f"{where}: unknown key '{unknown[0]}' (known: {', '.join(sorted(known))})")
    if "command" in entry:
        clash = sorted({"scene", "setup", "args", "output"} & set(entry))
        if clash:
            raise JobListError(f"{where}: give either 'command' or '{clash[0]}', not both")
        scene, setup, output, flags = _parse_tokens(where, _split_command(where, entry["command"]), flags_table)
    else:
        args = entry.get("args", [])
        tokens = shlex.split(args) if isinstance(args, str) else [str(a) for a in args]
        scene, setup, output, flags = _parse_tokens(where, tokens, flags_table)
        for key, value in (("scene", scene), ("setup", setup), ("output", output)):
            if value is not None:
                raise JobListError(f"{where}: give the {key} as '{key}', not inside 'args'")
        scene, setup, output = entry.get("scene"), entry.get("setup"), entry.get("output")
    if not output:
        raise JobListError(f"{where}: no output (-o FILE.exr, or 'output')")
    resolve = lambda p: os.path.abspath(os.path.join(base, os.path.expanduser(str(p))))
    output = resolve(output)
    name = entry.get("name", os.path.splitext(os.path.basename(output))[0])
    if not isinstance(name, str) or not _NAME.match(name) or not name.strip("."):
        raise JobListError(f"{where}: name '{name}' must be a plain file name: 1-100 letters, digits, '.', '_' "
                           "or '-', not '.' or '..'")
    slices = entry.get("slices", default_slices)
    if not isinstance(slices, int) or isinstance(slices, bool) or not 1 <= slices <= 100000:
        raise JobListError(f"{where}: slices must be an integer from 1 to 100000, got {slices!r}")
    return Job(name, resolve(scene) if scene else None, resolve(setup) if setup else None, flags, output, slices)


def load_jobs(path, default_slices, flags_table):
    """The jobs of a job list file, with every path absolute; JobListError names the file and the problem.
    flags_table: reference_flags() of the rsmref that will render them."""
    data = _load(path)
    entries = data.get("jobs") if isinstance(data, dict) else data
    if isinstance(data, dict) and set(data) - {"jobs"}:
        raise JobListError(f"{path}: unknown top-level key '{sorted(set(data) - {'jobs'})[0]}' (only 'jobs')")
    if not isinstance(entries, list) or not entries:
        raise JobListError(f"{path}: expected a non-empty list of jobs (or {{\"jobs\": [...]}})")
    base = os.path.dirname(os.path.abspath(path))
    jobs = [_job_from_entry(f"{path}: job {k + 1}", e, base, default_slices, flags_table)
            for k, e in enumerate(entries)]
    for kind, key in (("name", lambda j: j.name), ("output", lambda j: j.output)):
        seen = {}
        for k, job in enumerate(jobs):
            if key(job) in seen:
                raise JobListError(f"{path}: jobs {seen[key(job)] + 1} and {k + 1} have the same {kind} '{key(job)}'")
            seen[key(job)] = k
    return jobs


def file_digest(path):
    """SHA-256 of a file's bytes, or a marker naming the problem (rsmref reports it when the slice runs)."""
    try:
        with open(path, "rb") as f:
            return hashlib.sha256(f.read()).hexdigest()
    except OSError as e:
        return f"unreadable: {e.strerror}"


def _scene_file(path):
    """rsmref's choice of the scene file for a path (resolveScenePath in common/scene/setup.cpp)."""
    if not os.path.isdir(path):
        return path
    for folder in (path, os.path.join(path, "gltf")):
        if os.path.isdir(folder):
            found = sorted(os.path.join(folder, n) for n in os.listdir(folder)
                           if n.lower().endswith((".gltf", ".glb")) and os.path.isfile(os.path.join(folder, n)))
            if found:
                return found[0] if len(found) == 1 else None
    return None


def scene_files(path):
    """The files rsmref reads for a scene path: the .gltf/.glb and the buffers and images a .gltf names (data: URIs
    are none), or [] when the path does not resolve to one scene file."""
    scene = _scene_file(path)
    if scene is None:
        return []
    files = [scene]
    if scene.lower().endswith(".gltf"):
        try:
            with open(scene, encoding="utf-8") as f:
                gltf = json.load(f)
        except (OSError, ValueError):
            return files
        uris = [b.get("uri") for key in ("buffers", "images") for b in gltf.get(key, []) if isinstance(b, dict)]
        files += [os.path.join(os.path.dirname(scene), urllib.parse.unquote(uri))
                  for uri in uris if isinstance(uri, str) and not uri.startswith("data:")]
    return files


def scene_digest(path):
    """SHA-256 over the scene file and the buffers and images a .gltf names: the scene by content."""
    files = scene_files(path)
    if not files:
        return f"unresolved: {path}"
    h = hashlib.sha256(file_digest(files[0]).encode())
    for f in files[1:]:
        h.update(b"\0" + file_digest(f).encode())
    return h.hexdigest()


def job_inputs(job):
    """Every file (and the scene folder) the job reads, as given: scene, its buffers and images, setup file."""
    inputs = ([job.scene] + scene_files(job.scene)) if job.scene else []
    return inputs + ([job.setup] if job.setup else [])


def _inside(path, folder):
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def check_paths(jobs, job_list, work_dir, more_inputs=None):
    """Refuses (JobListError) any output that resolves, after symlinks, to an input of any job, the job list, a
    folder, a path in the work folder, or another job's output; and a job folder that holds an input or the job
    list. more_inputs: per job, further files it reads (rsmref's own list, from the pre-flight)."""
    real = os.path.realpath
    inputs = []  # (resolved path, what)
    for k, job in enumerate(jobs):
        for p in job_inputs(job) + list((more_inputs or {}).get(k, [])):
            inputs.append((real(p), f"an input of job {k + 1} ('{job.name}'): {p}"))
    inputs.append((real(job_list), "the job list"))
    work = real(work_dir)
    outputs = {}
    for k, job in enumerate(jobs):
        where = f"{job_list}: job {k + 1} ('{job.name}')"
        out = real(job.output)
        if os.path.isdir(out):
            raise JobListError(f"{where}: the output {job.output} is a folder")
        for path, what in inputs:
            if out == path:
                raise JobListError(f"{where}: the output {job.output} is {what}; refusing to overwrite it")
        if _inside(out, work):
            raise JobListError(f"{where}: the output {job.output} is in the work folder {work_dir}, where the "
                               "driver keeps and removes its own files")
        if out in outputs:
            raise JobListError(f"{where}: the output {job.output} is the same file as job {outputs[out] + 1}'s "
                               f"output {jobs[outputs[out]].output}")
        outputs[out] = k
        job_dir = real(os.path.join(work_dir, job.name))
        for path, what in inputs:
            if _inside(path, job_dir):
                raise JobListError(f"{where}: its work folder {job_dir} holds {what}")
