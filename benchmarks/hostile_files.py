"""Hostile-input corpus for the command line: files and options an attacker or a careless
user would give, generated here (no committed blobs), each with the outcome it must have.

Every case runs ``python -m fuzzycosim`` in a child process whose working folder is an
empty case folder, with ``TMPDIR`` pointing into the case, and is held when

- the exit status is the expected one (2 for a refused input, with one line
  ``fuzzycosim: error: ...`` naming the cause, and no traceback);
- nothing was written outside the case's workspace (the case folder holds only its
  workspace and temporary folder afterwards; absolute targets named by the input do not
  exist);
- the temporary folder is empty after the process ended (every exit path cleans up);
- the child's peak memory stays under the case's bound;
- the case's own check (files on disk, ``run.json``) passes.

``python -m benchmarks.hostile`` runs this corpus after the FMU cases; the tests run it
case by case (``tests/orchestrator/test_hostile_corpus.py``).
"""

from __future__ import annotations

import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["CASES", "Case", "Context", "Outcome", "make_context", "run_case"]

ROOT = Path(__file__).resolve().parent.parent
MiB = 1 << 20


@dataclass
class Context:
    """What the cases build on: the build folder (FMUs, packed systems) and a system's texts."""

    build: Path
    ssp: Path  # the packed pendulum-ffb system
    yaml_text: str  # pendulum-ffb.yaml
    crasher: Path | None = None  # the Crasher test FMU (tests/fmus/crasher), built by make_context
    crasher_pythonfmu: Path | None = None  # the same on pythonfmu's wrapper (messages are printf formats)


@dataclass
class Outcome:
    """What happened to one case."""

    name: str
    held: bool
    reasons: list[str]
    returncode: int
    stderr: str
    peak_rss_mb: float
    seconds: float  # of the command (the input's generation excluded)
    skipped: str | None = None  # why the case could not be run here (no permission to mount)


@dataclass
class Case:
    """One hostile input.

    Attributes
    ----------
    name, kind : str
        What it is; its class (confinement, resources, data, one-line).
    make : callable
        ``make(ws, ctx) -> argv`` writes the case's files into the workspace ``ws`` and
        returns the command line after ``fuzzycosim --workspace ws``.
    rc : int
        Expected exit status.
    text : str, optional
        Regular expression the error output must match.
    check : callable, optional
        ``check(ws) -> problem or None``, after the run.
    max_rss_mb : float
        Peak memory bound of the child, MB.
    signal_after : tuple, optional
        ``(signal, marker)``: send the signal once ``marker`` (a path relative to ``ws``)
        exists and holds ``"running"``.
    fsize : int, optional
        File-size limit of the child, bytes (``RLIMIT_FSIZE``: writes beyond it fail as
        on a full disk).
    concurrent : bool
        Start a first run and, once it holds the output folder, this one.
    absent : list of str
        Absolute paths that must not exist afterwards.
    then : callable, optional
        ``then(ctx) -> argv``: a command run after the case, before the checks (the
        temporary folder must be empty after it).
    first, first_marker : callable, str
        With ``concurrent``: the first command and the file that says it is running.
    ignore_sigint, group_signal : bool
        Start the child with ``SIGINT`` ignored; send ``signal_after`` to its whole process
        group (as a terminal sends Ctrl-C to a command and the processes it started).
    """

    name: str
    kind: str
    make: Callable[[Path, Context], list[str]]
    rc: int = 2
    text: str | None = None
    check: Callable[[Path], str | None] | None = None
    max_rss_mb: float = 400.0
    signal_after: tuple[int, str] | None = None
    fsize: int | None = None
    concurrent: bool = False
    absent: list[str] = field(default_factory=list)  # absolute paths that must not exist afterwards
    then: Callable[[Context], list[str]] | None = None  # a command run afterwards (same workspace)
    first: Callable[[Context], list[str]] | None = None  # with concurrent: the first command (default a run)
    first_marker: str = "runs/pendulum-ffb/run.json"  # with concurrent: what says the first one runs
    ignore_sigint: bool = False  # the child starts with SIGINT ignored (nohup, a script's background job)
    group_signal: bool = False  # signal_after goes to the child's process group (a terminal's Ctrl-C)
    kill_helpers_after: str | None = None  # once this marker runs: SIGKILL the helpers in ws/helpers.pid
    tmpfs: int | None = None  # bytes of a tmpfs mounted at ws/full for the case (root only; else skipped)


# ---------------------------------------------------------------------- helpers
def _run(ctx: Context, system: str, *extra: str) -> list[str]:
    return ["run", system, "--build-dir", str(ctx.build), "--no-progress", "--stop", "0.01", *extra]


def _ssd(ctx: Context) -> str:
    with zipfile.ZipFile(ctx.ssp) as zf:
        return zf.read("SystemStructure.ssd").decode()


def _rewrite_ssp(ctx: Context, dst: Path, edit: Callable[[str], str] = lambda s: s,
                 extra: dict[str, bytes] | None = None) -> Path:
    """A copy of the packed system with its SSD edited and entries added."""
    with zipfile.ZipFile(ctx.ssp) as src, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as out:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "SystemStructure.ssd":
                data = edit(data.decode()).encode()
            out.writestr(info.filename, data)
        for name, data in (extra or {}).items():
            out.writestr(name, data)
    return dst


def _yaml(ws: Path, ctx: Context, name: str, edit: Callable[[str], str]) -> Path:
    p = ws / name
    p.write_text(edit(ctx.yaml_text))
    return p


def _record(ws: Path, folder: str = "runs/pendulum-ffb") -> dict:
    try:
        return json.loads((ws / folder / "run.json").read_text())
    except (OSError, ValueError):
        return {}


def _whole_rows(path: Path) -> str | None:
    """None if ``path`` is a CSV whose every row has the header's number of fields."""
    try:
        text = path.read_text()
    except OSError as exc:
        return f"{path.name} unreadable ({exc})"
    if not text.endswith("\n"):
        return f"{path.name} does not end with a whole row"
    lines = text.splitlines()
    n = lines[0].count(",")
    bad = [i for i, line in enumerate(lines) if line.count(",") != n]
    if bad:
        return f"{path.name}: row {bad[0]} has another number of fields"
    for line in lines[1:]:
        for x in line.split(","):
            float(x)
    return None


# ---------------------------------------------------------------------- cases
def _renamed(name: str) -> Callable[[str], str]:
    """The packed system renamed to ``name``: the SSD's identifier and the study
    annotation's ``name``, which the reader prefers (the run folder is named after it)."""
    def rewrite(s: str) -> str:
        out = s.replace('name="pendulum_ffb"', f'name="{name}"').replace('"name": "pendulum-ffb"', f'"name": "{name}"')
        assert out != s, "the packed system's name was not found"
        return out
    return rewrite


def _name_escape(ws: Path, ctx: Context) -> list[str]:
    p = _rewrite_ssp(ctx, ws / "escape.ssp", _renamed("../../escaped"))
    return _run(ctx, str(p))


def _name_absolute(ws: Path, ctx: Context) -> list[str]:
    target = ws.parent / "absolute-escape"
    p = _rewrite_ssp(ctx, ws / "abs.ssp", _renamed(str(target)))
    return _run(ctx, str(p))


def _source(value: str) -> Callable[[Path, Context], list[str]]:
    def make(ws: Path, ctx: Context) -> list[str]:
        (ws.parent / "InvertedPendulum.fmu").write_bytes(b"not used")
        p = _rewrite_ssp(ctx, ws / "src.ssp",
                         lambda s: s.replace('source="resources/InvertedPendulum.fmu"', f'source="{value}"'))
        return _run(ctx, str(p))
    return make


def _binding_escape(ws: Path, ctx: Context) -> list[str]:
    p = _rewrite_ssp(ctx, ws / "ssv.ssp",
                     lambda s: s.replace('source="resources/plant.ssv"', 'source="../../plant.ssv"'))
    return _run(ctx, str(p))


def _plot_escape(ws: Path, ctx: Context) -> list[str]:
    p = _rewrite_ssp(ctx, ws / "plot.ssp",
                     lambda s: s.replace('"file": "fig3_tracking.png"', '"file": "../../pwned.png"'))
    return _run(ctx, str(p), "--plot")


def _design_escape(ws: Path, ctx: Context) -> list[str]:
    p = _yaml(ws, ctx, "d.yaml", lambda s: re.sub(r"^name: .*$", "name: ../../escaped-design", s, flags=re.M))
    return ["design", str(p), "--build-dir", str(ws / "build")]


def _zip_entry(name: str, data: bytes = b"x", symlink: bool = False) -> Callable[[Path, Context], list[str]]:
    def make(ws: Path, ctx: Context) -> list[str]:
        info = zipfile.ZipInfo(name)
        if symlink:
            info.external_attr = (0o120777 << 16)
        p = ws / "slip.ssp"
        shutil.copy(ctx.ssp, p)
        with zipfile.ZipFile(p, "a") as zf:
            zf.writestr(info, data)
        return _run(ctx, str(p))
    return make


def _zip_bomb(ws: Path, ctx: Context) -> list[str]:
    """One entry of 1 GiB of zeros (about 1 MB compressed) beside a valid system."""
    p = ws / "bomb.ssp"
    shutil.copy(ctx.ssp, p)
    zero = bytes(16 * MiB)
    with zipfile.ZipFile(p, "a", zipfile.ZIP_DEFLATED) as zf:
        with zf.open("resources/zeros.bin", "w", force_zip64=True) as fh:
            for _ in range(64):
                fh.write(zero)
    return _run(ctx, str(p))


def _many_entries(ws: Path, ctx: Context) -> list[str]:
    p = ws / "many.ssp"
    shutil.copy(ctx.ssp, p)
    with zipfile.ZipFile(p, "a", zipfile.ZIP_STORED) as zf:
        for i in range(200_000):
            zf.writestr(f"resources/e/{i}", b"")
    return _run(ctx, str(p))


def _patched_archive(name: str, patch: Callable[[bytearray], None]) -> Callable[[Path, Context], list[str]]:
    """An archive holding the SSD stored uncompressed, with ``patch`` applied to its bytes."""
    def make(ws: Path, ctx: Context) -> list[str]:
        p = ws / name
        with zipfile.ZipFile(p, "w", zipfile.ZIP_STORED) as zf:
            zf.writestr("SystemStructure.ssd", _ssd(ctx))
        data = bytearray(p.read_bytes())
        patch(data)
        p.write_bytes(bytes(data))
        return _run(ctx, str(p))
    return make


def _flip_content_byte(data: bytearray) -> None:
    i = data.find(b"<ssd:System ")
    data[i + 1] ^= 0x20  # one byte of the stored entry changed: its CRC no longer matches


def _unknown_method(data: bytearray) -> None:
    for sig, off in ((b"PK\x03\x04", 8), (b"PK\x01\x02", 10)):  # compression method: 99 (AES), unsupported
        i = data.find(sig)
        data[i + off:i + off + 2] = (99).to_bytes(2, "little")


def _truncated(ws: Path, ctx: Context) -> list[str]:
    p = ws / "cut.ssp"
    data = ctx.ssp.read_bytes()
    p.write_bytes(data[: len(data) // 2])
    return _run(ctx, str(p))


def _ssd_text(body: Callable[[str], str], name: str = "x.ssp") -> Callable[[Path, Context], list[str]]:
    def make(ws: Path, ctx: Context) -> list[str]:
        return _run(ctx, str(_rewrite_ssp(ctx, ws / name, body)))
    return make


def _xml_bomb(s: str) -> str:
    ents = ['<!ENTITY a "xxxxxxxxxx">'] + [f'<!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">'
                                           for i in range(8)]
    head, rest = s.split("?>", 1)
    rest = rest.replace('description="', 'description="&i;', 1)
    return head + "?>\n<!DOCTYPE ssd [" + "".join(ents) + "]>" + rest


def _entity_content(s: str) -> str:
    head, rest = s.split("?>", 1)
    a = rest.index("<![CDATA[")
    b = rest.index("]]>", a)
    rest = rest[:a] + "&e;" + rest[b + 3:]  # the study annotation's content: an entity reference
    return head + '?>\n<!DOCTYPE ssd [<!ENTITY e SYSTEM "file:///etc/passwd">]>' + rest


def _duplicate_component(s: str) -> str:
    i = s.index("<ssd:Component ")
    j = s.index("</ssd:Component>") + len("</ssd:Component>")
    return s[:j] + s[i:j] + s[j:]


def _yaml_case(edit: Callable[[str], str], name: str = "y.yaml", *extra: str) -> Callable[[Path, Context], list[str]]:
    def make(ws: Path, ctx: Context) -> list[str]:
        return _run(ctx, str(_yaml(ws, ctx, name, edit)), *extra)
    return make


def _alias_bomb(s: str) -> str:
    lines = ['a: &a ["x","x","x","x","x","x","x","x","x"]']
    for i in range(1, 10):
        prev = chr(ord("a") + i - 1)
        lines.append(f"{chr(ord('a') + i)}: &{chr(ord('a') + i)} [{', '.join([f'*{prev}'] * 9)}]")
    return "\n".join(lines) + "\n" + re.sub(r"^description: .*$", "description: *j", s, count=1, flags=re.M)


def _fmu_path(make_fmu: Callable[[Path, Context], Path]) -> Callable[[Path, Context], list[str]]:
    def make(ws: Path, ctx: Context) -> list[str]:
        fmu = make_fmu(ws, ctx)
        p = _yaml(ws, ctx, "f.yaml", lambda s: s.replace("fmu: InvertedPendulum", f"fmu: {fmu.name}"))
        return _run(ctx, str(p))
    return make


def _garbage_fmu(ws: Path, ctx: Context) -> Path:
    p = ws / "garbage.fmu"
    p.write_bytes(os.urandom(3000))
    return p


def _garbage_binary(ws: Path, ctx: Context) -> Path:
    p = ws / "badbin.fmu"
    with zipfile.ZipFile(ctx.build / "fmus" / "InvertedPendulum.fmu") as src, zipfile.ZipFile(p, "w") as out:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.startswith("binaries/"):
                data = os.urandom(len(data) % 5000 + 100)
            out.writestr(info.filename, data)
    return p


def _missing_fmu(ws: Path, ctx: Context) -> Path:
    return ws / "missing.fmu"


def _scenario(text: str, suffix: str = ".yaml") -> Callable[[Path, Context], list[str]]:
    def make(ws: Path, ctx: Context) -> list[str]:
        p = ws / f"scenario{suffix}"
        p.write_text(text)
        return _run(ctx, "pendulum-ffb", "--scenario", str(p))
    return make


def _out_is_file(ws: Path, ctx: Context) -> list[str]:
    (ws / "afile").write_text("keep me\n")
    return _run(ctx, "pendulum-ffb", "--out", str(ws / "afile"))


def _previous_run(ws: Path) -> None:
    out = ws / "runs" / "pendulum-ffb"
    out.mkdir(parents=True)
    (out / "run.json").write_text(json.dumps({"status": "ok", "system": "previous", "plots": ["old.png"]}))
    (out / "results.csv").write_text("time,x\n0.0,1.0\n")
    (out / "old.png").write_bytes(b"old figure")


def _long_run(ws: Path, ctx: Context) -> list[str]:
    _previous_run(ws)
    return _run(ctx, "pendulum-ffb", "--stop", "60")


def _check_interrupted(word: str) -> Callable[[Path], str | None]:
    def check(ws: Path) -> str | None:
        rec = _record(ws)
        if rec.get("status") != "interrupted" or word not in str(rec.get("error")):
            return f"run.json status {rec.get('status')!r}, error {rec.get('error')!r}"
        if (ws / "runs/pendulum-ffb/old.png").exists():
            return "the previous run's figure is still beside the new record"
        return _whole_rows(ws / "runs/pendulum-ffb/results.csv")
    return check


def _check_killed(ws: Path) -> str | None:
    rec = _record(ws)
    if rec.get("status") != "running" or rec.get("system") != "pendulum-ffb":
        return f"after SIGKILL run.json says {rec.get('status')!r} of {rec.get('system')!r}"
    if (ws / "runs/pendulum-ffb/old.png").exists():
        return "the previous run's figure is still beside the new record"
    return _whole_rows(ws / "runs/pendulum-ffb/results.csv")


def _check_disk_full(ws: Path, folder: str = "runs/pendulum-ffb") -> str | None:
    rec = _record(ws, folder)
    if rec.get("status") != "failed" or not re.search(r"disk full.*: cannot write \S*results\.csv",
                                                      str(rec.get("error"))):
        return f"run.json status {rec.get('status')!r}, error {rec.get('error')!r}"
    return _whole_rows(ws / folder / "results.csv")


def _check_ok_inside(folder: str) -> Callable[[Path], str | None]:
    def check(ws: Path) -> str | None:
        hits = list(ws.glob(folder))
        return None if hits else f"nothing at {folder} inside the workspace"
    return check


def _huge_yaml(s: str) -> str:
    return s + "# " + "x" * (5 * MiB) + "\n"


# ---------------------------------------------------------------------- planted links, special files
VICTIM = "victim.txt"  # a file of the workspace outside the output folder, which must stay as it was
VICTIM_TEXT = "a file the run must not touch\n"


def _planted(name: str, folder: str = "runs/pendulum-ffb", target_dir: bool = False,
             command: Callable[[Context], list[str]] | None = None) -> Callable[[Path, Context], list[str]]:
    """A reused output folder with a symbolic link ``name`` pointing at the victim (a file, or
    with ``target_dir`` a folder ``victim-dir``) outside it."""
    def make(ws: Path, ctx: Context) -> list[str]:
        (ws / VICTIM).write_text(VICTIM_TEXT)
        (ws / "victim-dir").mkdir()
        out = ws / folder
        out.parent.mkdir(parents=True, exist_ok=True)
        if name:
            out.mkdir(exist_ok=True)
        link = out / name if name else out
        link.symlink_to(ws / "victim-dir" if target_dir else ws / VICTIM)
        return command(ctx) if command else _run(ctx, "pendulum-ffb")
    return make


def _victim_intact(ws: Path) -> str | None:
    if (ws / VICTIM).read_text() != VICTIM_TEXT:
        return f"the victim file was written: {(ws / VICTIM).read_text()[:60]!r}"
    left = list((ws / "victim-dir").iterdir())
    if left:
        return f"written into the linked folder: {[x.name for x in left][:3]}"
    return None


def _intact_and_ok(folder: str = "runs/pendulum-ffb") -> Callable[[Path], str | None]:
    def check(ws: Path) -> str | None:
        problem = _victim_intact(ws)
        if problem:
            return problem
        rec = json.loads((ws / folder / "run.json").read_text()) if (ws / folder / "run.json").exists() else {}
        if folder.startswith("runs/pendulum") and rec.get("status") != "ok":
            return f"run.json status {rec.get('status')!r}"
        return None
    return check


def _planted_design(link_folder: bool = False) -> Callable[[Path, Context], list[str]]:
    """``design`` of a YAML system into ``ws/build`` whose design record (or design folder)
    is a planted link to the victim."""
    def make(ws: Path, ctx: Context) -> list[str]:
        (ws / VICTIM).write_text(VICTIM_TEXT)
        (ws / "victim-dir").mkdir()
        p = _yaml(ws, ctx, "d.yaml", lambda s: re.sub(r"^name: .*$", "name: linked-design", s, flags=re.M))
        (ws / "build").mkdir()
        if link_folder:
            (ws / "build" / "design").symlink_to(ws / "victim-dir")
        else:
            (ws / "build" / "design").mkdir()
            (ws / "build" / "design" / "linked-design.json").symlink_to(ws / VICTIM)
        return ["design", str(p), "--build-dir", str(ws / "build")]
    return make


def _planted_export(ws: Path, ctx: Context) -> list[str]:
    """``export`` of a YAML system whose generated sources (``model.py``, ``__init__.py``)
    and packed system (``system.ssp``, written through ``system.ssp.part``) are planted links."""
    (ws / VICTIM).write_text(VICTIM_TEXT)
    (ws / "victim-dir").mkdir()
    name = f"linked-export-{os.getpid()}"
    p = _yaml(ws, ctx, "e.yaml", lambda s: re.sub(r"^name: .*$", f"name: {name}", s, flags=re.M))
    src = ctx.build / "export" / (name.replace("-", "_") + "_loop")
    shutil.rmtree(src, ignore_errors=True)
    src.mkdir(parents=True)
    for f in ("model.py", "__init__.py", "system.ssp", "system.ssp.part"):
        (src / f).symlink_to(ws / VICTIM)
    return ["export", str(p), "--build-dir", str(ctx.build), "--out", str(ws / "loops")]


def _export_ok(ws: Path) -> str | None:
    problem = _victim_intact(ws)
    if problem:
        return problem
    return None if list((ws / "loops").glob("*.fmu")) else "no exported FMU in loops/"


def _sweep_argv(ctx: Context, *extra: str) -> list[str]:
    return ["sweep", "pendulum-ffb", "--param", "plant.m=0.1:0.12:2", "--stop", "0.01", "--workers", "1",
            "--no-progress",
            "--build-dir", str(ctx.build), "--out", "sweep", *extra]


def _special_input(kind: str, option: str) -> Callable[[Path, Context], list[str]]:
    """``/dev/zero``, a FIFO or a link to ``/dev/zero`` given where a file is read."""
    def make(ws: Path, ctx: Context) -> list[str]:
        if kind == "fifo":
            path = ws / ("model.fmu" if option == "fmu" else "input.yaml")
            os.mkfifo(path)
        elif kind == "zero-link":
            path = ws / ("zero.ssp" if option == "system" else "zero.yaml")
            path.symlink_to("/dev/zero")
        else:
            path = Path("/dev/zero")
        if option == "--scenario":
            return _run(ctx, "pendulum-ffb", "--scenario", str(path))
        if option == "--spec":
            return ["sweep", "--spec", str(path), "--build-dir", str(ctx.build), "--out", "sweep"]
        if option == "fmu":
            p = _yaml(ws, ctx, "f.yaml", lambda s: s.replace("fmu: InvertedPendulum", f"fmu: {path.name}"))
            return _run(ctx, str(p))
        return _run(ctx, str(path))
    return make


def _yaml_sub(pattern: str, repl: str) -> Callable[[str], str]:
    return lambda s: re.sub(pattern, repl, s, count=1, flags=re.M)


def _spec(text: str) -> Callable[[Path, Context], list[str]]:
    def make(ws: Path, ctx: Context) -> list[str]:
        (ws / "spec.yaml").write_text(text)
        return ["sweep", "--spec", str(ws / "spec.yaml"), "--build-dir", str(ctx.build), "--out", "sweep",
                "--no-progress", "--workers", "1"]
    return make


def _check_no_sweep_rows(ws: Path) -> str | None:
    return "a run reached the workers" if (ws / "sweep" / "rows.jsonl").exists() else None


def _unit_factor_zero(s: str) -> str:
    return re.sub(r'(<ssc:BaseUnit[^>]*?)factor="[^"]*"', r'\1factor="0"', s, count=1) if 'factor="' in s.split(
        "<ssc:BaseUnit", 1)[-1][:200] else s.replace("<ssc:BaseUnit ", '<ssc:BaseUnit factor="0" ', 1)


def _long_sweep(ctx: Context) -> list[str]:
    return ["sweep", "pendulum-ffb", "--param", "plant.m=0.1:0.2:40", "--stop", "3", "--workers", "1",
            "--no-progress", "--build-dir", str(ctx.build), "--out", "sweep"]


def _check_sweep_interrupted(ws: Path) -> str | None:
    try:
        meta = json.loads((ws / "sweep" / "sweep.json").read_text())
    except (OSError, ValueError) as exc:
        return f"sweep.json unreadable: {exc}"
    if meta.get("status") != "interrupted":
        return f"sweep.json status {meta.get('status')!r}"
    err = (ws.parent / "stderr.txt").read_text(errors="replace").strip().splitlines()
    if len(err) != 1 or not err[0].startswith("fuzzycosim: interrupted: "):
        return f"not one line on stderr: {len(err)} lines, {err[:2]!r}"
    return None



def _external_cluster(ws: Path, ctx: Context) -> list[str]:
    """A Dask scheduler and one worker of this installation on a free local port; their pids in
    ``helpers.pid`` (the scheduler first)."""
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    (ws.parent / "worker").mkdir(exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(ws.parent / "worker")}  # the helpers' own
    log = open(ws.parent / "cluster-stderr.txt", "ab")  # noqa: SIM115 - closed with the helpers
    address = f"tcp://127.0.0.1:{port}"
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                              "--port", str(port), "--dashboard-address", ":0"], env=env, stdout=log, stderr=log,
                             cwd=ws.parent)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                               "--nworkers", "1", "--local-directory", str(ws.parent / "worker"),
                               "--dashboard-address", ":0"], env=env, stdout=log, stderr=log, cwd=ws.parent)
    (ws / "helpers.pid").write_text(f"{sched.pid}\n{worker.pid}\n")
    return [*_long_sweep(ctx), "--scheduler", address]


def _check_sweep_lost(ws: Path) -> str | None:
    try:
        meta = json.loads((ws / "sweep" / "sweep.json").read_text())
    except (OSError, ValueError) as exc:
        return f"sweep.json unreadable: {exc}"
    if meta.get("status") != "interrupted" or meta.get("failed"):
        return f"sweep.json status {meta.get('status')!r}, {meta.get('failed')} failed rows"
    return None


# ---------------------------------------------------------------------- an FMU that crashes the process
CRASH_YAML = """name: crash
description: the Crasher test FMU alone
stop_time: 0.05
step_size: 0.001
components:
  crash:
    fmu: Crasher.fmu
    parameters: {{mode: {mode}, chatter: {chatter}, x: 0.0}}
connections: []
record: ["crash.*"]
"""


def _crash(mode: int, chatter: int = 0, *extra: str, pythonfmu: bool = False) -> Callable[[Path, Context], list[str]]:
    """A system of the Crasher test FMU crashing with ``mode`` at t = 5 ms."""
    def make(ws: Path, ctx: Context) -> list[str]:
        fmu = ctx.crasher_pythonfmu if pythonfmu else ctx.crasher
        assert fmu is not None, "make_context builds the Crasher test FMU"
        shutil.copy(fmu, ws / "Crasher.fmu")
        (ws / "crash.yaml").write_text(CRASH_YAML.format(mode=mode, chatter=chatter))
        return [*_run(ctx, str(ws / "crash.yaml"))[:-2], *extra]
    return make


def _check_crashed(exit_key: str, exit_value: object) -> Callable[[Path], str | None]:
    """``run.json`` says crashed, with the signal or exit status and the FMU's last log lines,
    and stderr holds one line."""
    def check(ws: Path) -> str | None:
        rec = _record(ws, "runs/crash")
        if rec.get("status") != "crashed" or (rec.get("exit") or {}).get(exit_key) != exit_value:
            return f"run.json status {rec.get('status')!r}, exit {rec.get('exit')!r}"
        log = rec.get("fmu_log") or []
        if not log or "step 4 at t = 0.003" not in log[-1]:
            return f"run.json's last FMU log lines {log[-2:]!r}"
        if not 0.003 <= (rec.get("simulated_time_s") or -1) <= 0.005:
            return f"simulated_time_s {rec.get('simulated_time_s')!r}"
        err = (ws.parent / "stderr.txt").read_text(errors="replace").strip().splitlines()
        if len(err) != 1:
            return f"not one line on stderr: {len(err)} lines, {err[:3]!r}"
        return _whole_rows(ws / "runs/crash/results.csv")
    return check


def _check_unformatted(ws: Path) -> str | None:
    rec = _record(ws, "runs/crash")
    log = rec.get("fmu_log") or []
    if rec.get("status") != "crashed" or not log or "%s%s%n [not formatted" not in log[-1]:
        return f"run.json status {rec.get('status')!r}, last FMU log lines {log[-2:]!r}"
    return None


def _check_log_kept(ws: Path) -> str | None:
    rec = _record(ws, "runs/crash")
    if rec.get("status") != "ok":
        return f"run.json status {rec.get('status')!r}"
    return None


CASES: list[Case] = [
    # --- writes outside the output folder
    Case("SSD system name ../../escaped", "confinement", _name_escape, rc=0,
         check=_check_ok_inside("runs/_.._escaped/run.json")),
    Case("SSD system name an absolute path", "confinement", _name_absolute, rc=0,
         check=_check_ok_inside("runs/*absolute-escape/run.json")),
    Case("component source absolute (/etc/hostname)", "confinement", _source("/etc/hostname"),
         text="source '/etc/hostname' lies outside the archive"),
    Case("component source ../InvertedPendulum.fmu", "confinement", _source("../../InvertedPendulum.fmu"),
         text="lies outside the archive"),
    Case("parameter binding source ../../plant.ssv", "confinement", _binding_escape, text="lies outside the archive"),
    Case("plot file ../../pwned.png in the study annotation", "confinement", _plot_escape,
         text="must be a plain file name"),
    Case("YAML name ../../escaped-design (design record)", "confinement", _design_escape, rc=0,
         check=_check_ok_inside("build/design/*escaped-design*")),
    Case("archive entry ../evil.txt (zip slip)", "confinement", _zip_entry("../evil.txt"),
         text="refusing archive entry '../evil.txt'"),
    Case("archive entry /tmp/evil.txt (absolute)", "confinement", _zip_entry("/tmp/fcs-evil.txt"),
         text="refusing archive entry", absent=["/tmp/fcs-evil.txt"]),
    Case("archive entry that is a symbolic link", "confinement", _zip_entry("resources/link", b"/etc/passwd", True),
         text="refusing archive entry 'resources/link'"),
    # --- planted symbolic links in a reused output folder (issue 27)
    Case("planted link .lock -> a victim file", "confinement", _planted(".lock"), rc=0, check=_intact_and_ok()),
    Case("planted link results.csv -> a victim file", "confinement", _planted("results.csv"), rc=0,
         check=_intact_and_ok()),
    Case("planted link .run.json.<pid>.tmp guesses and run.json -> a victim file", "confinement",
         _planted("run.json"), rc=0, check=_intact_and_ok()),
    Case("planted link fig3_tracking.png -> a victim file (--plot)", "confinement",
         _planted("fig3_tracking.png", command=lambda ctx: _run(ctx, "pendulum-ffb", "--plot")), rc=0,
         check=_intact_and_ok()),
    Case("planted link compare/ -> a victim folder (--plot)", "confinement",
         _planted("compare", target_dir=True, command=lambda ctx: _run(ctx, "pendulum-ffb", "--plot")),
         text="comparison folder .*compare is a symbolic link", check=_victim_intact),
    Case("output folder itself a link -> a victim folder", "confinement", _planted("", target_dir=True),
         text="output folder .* is a symbolic link", check=_victim_intact),
    Case("planted link sweep.json -> a victim file", "confinement",
         _planted("sweep.json", folder="sweep", command=_sweep_argv), rc=0, check=_victim_intact),
    Case("planted link sweep .lock and results.csv -> a victim file", "confinement",
         lambda ws, ctx: (_planted("results.csv", folder="sweep")(ws, ctx),
                          (ws / "sweep" / ".lock").symlink_to(ws / VICTIM), _sweep_argv(ctx))[-1],
         rc=0, check=_victim_intact),
    Case("planted link sweep runs/ -> a victim folder (--trajectories)", "confinement",
         _planted("runs", folder="sweep", target_dir=True,
                  command=lambda ctx: _sweep_argv(ctx, "--trajectories")),
         text="is a symbolic link", check=_victim_intact),
    Case("planted link design record -> a victim file", "confinement", _planted_design(), rc=0,
         check=lambda ws: _victim_intact(ws) or _check_ok_inside("build/design/linked-design.json")(ws)),
    Case("planted link design/ -> a victim folder", "confinement", _planted_design(link_folder=True),
         text="design folder .*design is a symbolic link", check=_victim_intact),
    Case("planted links in export's sources and packed system -> a victim file", "confinement", _planted_export,
         rc=0, check=_export_ok, max_rss_mb=600),
    # --- resources
    Case("1 GiB zip bomb in an .ssp", "resources", _zip_bomb, text="compression ratio above 200", max_rss_mb=300),
    Case("200,000-entry archive", "resources", _many_entries, text="2000[0-9][0-9] entries .limit 20000.",
         max_rss_mb=400),
    Case("archive entry name of 5000 characters", "resources", _zip_entry("resources/" + "n" * 5000),
         text="archive entry name of 5010 characters"),
    Case("YAML alias bomb (1.2 KB)", "resources", _yaml_case(_alias_bomb), text="aliases", max_rss_mb=300),
    Case("YAML nested 5000 deep", "resources", _yaml_case(lambda s: s + "x: " + "[" * 5000 + "]" * 5000 + "\n"),
         text="nested"),
    Case("YAML of 5 MB", "resources", _yaml_case(_huge_yaml), text="more than a system file may hold"),
    Case("XML billion laughs in the SSD", "resources", _ssd_text(_xml_bomb),
         text="a document type with declarations|entity amplification"),
    # the recorder that preallocated took 1.2 GB here before the first step; 400 MB leaves room
    # for a machine's first run, which compiles the model kernels (LLVM: about 230 MB)
    Case("--stop 1e4 (1e7 steps): memory flat, no preallocation", "resources",
         lambda ws, ctx: _run(ctx, "pendulum-ffb", "--stop", "1e4"), rc=143, text="terminated at t = ",
         signal_after=(signal.SIGTERM, "runs/pendulum-ffb/run.json"), max_rss_mb=400,
         check=_check_interrupted("SIGTERM")),
    Case("--stop 1e9 (1e12 steps)", "resources", lambda ws, ctx: _run(ctx, "pendulum-ffb", "--stop", "1e9"),
         text="exceed the limit of 100000000", max_rss_mb=300),
    Case("--stop 1e12", "resources", lambda ws, ctx: _run(ctx, "pendulum-ffb", "--stop", "1e12"),
         text="--stop 1e\\+12 is above the largest accepted value"),
    Case("sweep grid of 1e10 points", "resources",
         lambda ws, ctx: ["sweep", "pendulum-ffb", "--param", "plant.m=0.1:0.2:100000",
                          "--param", "plant.l=0.4:0.6:100000", "--out", "sweep"],
         text="more than the limit of 100,000", max_rss_mb=300),
    Case("--scenario /dev/zero", "resources", _special_input("dev", "--scenario"),
         text="is a device, not a regular file", max_rss_mb=300),
    Case("--spec /dev/zero", "resources", _special_input("dev", "--spec"), text="is a device, not a regular file",
         max_rss_mb=300),
    Case(".ssp that is a link to /dev/zero", "resources", _special_input("zero-link", "system"),
         text="is a device, not a regular file", max_rss_mb=300),
    Case("FIFO as --scenario (no writer)", "resources", _special_input("fifo", "--scenario"),
         text="is a FIFO, not a regular file", max_rss_mb=300),
    Case("FIFO as fmu: (no writer)", "resources", _special_input("fifo", "fmu"),
         text="is a FIFO, not a regular file", max_rss_mb=300),
    # --- data mixed or misreported
    Case("second run into an output folder in use", "data", lambda ws, ctx: _run(ctx, "pendulum-ffb"),
         concurrent=True, text="is in use by another run"),
    Case("run killed (SIGKILL) after a previous run; the next command sweeps its temporary folders", "data",
         _long_run, rc=-9, signal_after=(signal.SIGKILL, "runs/pendulum-ffb/run.json"), check=_check_killed,
         then=lambda ctx: _run(ctx, "pendulum-ffb", "--out", "runs/other")),
    Case("run terminated (SIGTERM)", "data", _long_run, rc=143, text="terminated at t = ",
         signal_after=(signal.SIGTERM, "runs/pendulum-ffb/run.json"), check=_check_interrupted("SIGTERM")),
    Case("run interrupted (SIGINT)", "data", _long_run, rc=130, text="interrupted at t = ",
         signal_after=(signal.SIGINT, "runs/pendulum-ffb/run.json"), check=_check_interrupted("Ctrl-C")),
    Case("disk full while recording", "data", lambda ws, ctx: _run(ctx, "pendulum-ffb", "--stop", "2"),
         fsize=300_000, text="disk full.*: cannot write \\S*results\\.csv", check=_check_disk_full),
    Case("disk full (a 256 KB tmpfs as the output folder's disk)", "data",
         lambda ws, ctx: _run(ctx, "pendulum-ffb", "--stop", "2", "--out", str(ws / "full" / "run")),
         tmpfs=256 << 10, text="disk full: cannot write \\S*full/run/results\\.csv",
         check=lambda ws: _check_disk_full(ws, "full/run")),
    Case("SIGTERM while SIGINT is ignored (nohup, a script's background job)", "data", _long_run, rc=143,
         text="terminated at t = ", signal_after=(signal.SIGTERM, "runs/pendulum-ffb/run.json"), ignore_sigint=True,
         check=_check_interrupted("SIGTERM")),
    Case("SIGHUP (terminal closed)", "data", _long_run, rc=129, text="terminated at t = ",
         signal_after=(signal.SIGHUP, "runs/pendulum-ffb/run.json"), check=_check_interrupted("SIGHUP")),
    Case("SIGQUIT", "data", _long_run, rc=131, text="terminated at t = ",
         signal_after=(signal.SIGQUIT, "runs/pendulum-ffb/run.json"), check=_check_interrupted("SIGQUIT")),
    Case("SIGUSR1", "data", _long_run, rc=138, text="terminated at t = ",
         signal_after=(signal.SIGUSR1, "runs/pendulum-ffb/run.json"), check=_check_interrupted("SIGUSR1")),
    Case("second sweep into a sweep folder in use", "data", lambda ws, ctx: _sweep_argv(ctx), concurrent=True,
         first=_long_sweep, first_marker="sweep/sweep.json", text="is in use by another sweep"),
    Case("Ctrl-C on a sweep (the whole process group)", "data", lambda ws, ctx: _long_sweep(ctx), rc=130,
         signal_after=(signal.SIGINT, "sweep/sweep.json"), group_signal=True, check=_check_sweep_interrupted),
    Case("external Dask scheduler killed mid-sweep", "data", _external_cluster, text="was lost.*--resume",
         kill_helpers_after="sweep/sweep.json", check=_check_sweep_lost, max_rss_mb=500),
    Case("--set plant.n_substeps=4294967301", "data",
         lambda ws, ctx: _run(ctx, "pendulum-ffb", "--set", "plant.n_substeps=4294967301"),
         text="outside the FMI Integer range"),
    Case("duplicate component in YAML", "data",
         _yaml_case(lambda s: s.replace("components:\n", "components:\n  plant:\n    fmu: InvertedPendulum\n", 1)),
         text="duplicate key 'plant'"),
    Case("duplicate component in the SSD", "data", _ssd_text(_duplicate_component),
         text="duplicate component name 'plant'"),
    Case("duplicate connector in the SSD", "data",
         _ssd_text(lambda s: s.replace('<ssd:Connector name="m" kind="parameter">',
                                       '<ssd:Connector name="mc" kind="parameter">', 1)),
         text="duplicate connector 'mc'"),
    Case("FMU that segfaults the process", "data", _crash(1), rc=139, text="killed by SIGSEGV",
         check=_check_crashed("signal", "SIGSEGV")),
    Case("FMU that calls abort()", "data", _crash(2), rc=134, text="killed by SIGABRT",
         check=_check_crashed("signal", "SIGABRT")),
    Case("FMU that calls exit(3)", "data", _crash(3), rc=3, text="ended with exit status 3",
         check=_check_crashed("exit_status", 3)),
    Case("FMU that crashes while logging 4 KB a step", "resources", _crash(1, 4096), rc=139,
         text="killed by SIGSEGV", check=_check_crashed("signal", "SIGSEGV")),
    Case("FMU log message '%s%s%n' (project runtime)", "data", _crash(4), rc=0, check=_check_log_kept),
    Case("FMU log message '%s%s%n' as a printf format (pythonfmu's wrapper, the logger proxy)", "data",
         _crash(4, pythonfmu=True), rc=0, check=_check_log_kept),
    Case("FMU log message '%s%s%n', then abort() (pythonfmu's wrapper): the message in the record", "data",
         _crash(6, pythonfmu=True), rc=134, text="killed by SIGABRT", check=_check_unformatted),
    # --- one line, exit 2
    Case("FMU file missing", "one-line", _fmu_path(_missing_fmu), text="missing.fmu does not exist"),
    Case("FMU that is not a zip file", "one-line", _fmu_path(_garbage_fmu), text="cannot read the model description"),
    Case("FMU with a garbage binary", "one-line", _fmu_path(_garbage_binary), text="cannot load the binary"),
    Case("--out is a file", "one-line", _out_is_file, text="exists and is not a folder"),
    Case("--out under /proc", "one-line", lambda ws, ctx: _run(ctx, "pendulum-ffb", "--out", "/proc/fcs-run"),
         text="cannot write into the output folder"),
    Case("--stop 1e300", "one-line", lambda ws, ctx: _run(ctx, "pendulum-ffb", "--stop", "1e300"),
         text="above the largest accepted value"),
    Case("--realtime 1e-300", "one-line", lambda ws, ctx: _run(ctx, "pendulum-ffb", "--realtime", "1e-300"),
         text="below the smallest accepted factor"),
    Case("--init-tolerance nan", "one-line", lambda ws, ctx: _run(ctx, "pendulum-ffb", "--init-tolerance", "nan"),
         text="must be a finite number > 0"),
    Case("--scheduler garbage", "one-line",
         lambda ws, ctx: ["sweep", "pendulum-ffb", "--seeds", "1..2", "--scheduler", "garbage"],
         text="expected an address like tcp://HOST:PORT"),
    Case("infinite plant parameter in a designed system", "one-line",
         _yaml_case(lambda s: s.replace("m: 0.1,", "m: .inf,", 1)), text="plant parameter m = inf is not finite"),
    Case("scenario event at t = inf", "one-line",
         _scenario("events:\n  - {time: .inf, model: plant, variable: disturbance, action: bias, value: 1}\n"),
         text="time inf is not a finite number"),
    Case("scenario event at t = NaN", "one-line",
         _scenario("events:\n  - {time: .nan, model: plant, variable: disturbance, action: bias, value: 1}\n"),
         text="time nan is not a finite number"),
    Case("scenario JSON nested 100,000 deep", "one-line",
         _scenario('{"events": ' + "[" * 100_000 + "]" * 100_000 + "}", ".json"), text="nested too deeply"),
    Case("archive entry with a bad CRC", "one-line", _patched_archive("crc.ssp", _flip_content_byte),
         text="corrupt archive"),
    Case("archive entry with an unknown compression method", "one-line",
         _patched_archive("method.ssp", _unknown_method), text="corrupt archive"),
    Case("truncated .ssp", "one-line", _truncated, text="not a zip archive"),
    Case("entity reference in SSD element content", "one-line", _ssd_text(_entity_content),
         text="a document type with declarations"),
    Case("YAML with a !!python tag", "one-line",
         _yaml_case(lambda s: s.replace("description:", "x: !!python/object/apply:os.system ['true']\ndescription:",
                                        1)), text="not valid YAML"),
    Case("YAML that is not UTF-8", "one-line",
         lambda ws, ctx: (((ws / "l1.yaml").write_bytes(b"name: \xff\xfe\n")), _run(ctx, str(ws / "l1.yaml")))[1],
         text="not UTF-8"),
    Case("parameters: as a list", "one-line",
         _yaml_case(_yaml_sub(r"^    parameters: \{mc.*$", "    parameters: [1, 2]")),
         text="'parameters' must be a mapping"),
    Case("record_decimation: [1]", "one-line", _yaml_case(lambda s: s + "record_decimation: [1]\n"),
         text="record_decimation must be a whole number"),
    Case("record_decimation: abc", "one-line", _yaml_case(lambda s: s + "record_decimation: abc\n"),
         text="record_decimation must be a whole number"),
    Case("record_decimation: 2.7 (not silently 2)", "one-line", _yaml_case(lambda s: s + "record_decimation: 2.7\n"),
         text="record_decimation must be a whole number, got 2.7"),
    Case("design: [1]", "one-line", _yaml_case(_yaml_sub(r"^design:\n(  .*\n)+", "design: [1]\n")),
         text="'design' must be a mapping"),
    Case("record: 5", "one-line", _yaml_case(_yaml_sub(r"^record: .*$", "record: 5")),
         text="'record' must be a list"),
    Case("integer parameter of 5000 digits", "one-line",
         _yaml_case(lambda s: s.replace("mc: 1.0", "mc: " + "9" * 5000)),
         text="a value cannot be read"),
    Case("integer parameter of 400 digits", "one-line", _yaml_case(lambda s: s.replace("mc: 1.0", "mc: " + "9" * 400)),
         text="too large a number"),
    Case("parameter 9**9**9", "one-line", _yaml_case(lambda s: s.replace("mc: 1.0", "mc: 9**9**9")),
         text="'9\\*\\*9\\*\\*9' is too large a number"),
    Case("stop_time: 1e300 in YAML", "one-line",
         lambda ws, ctx: _run(ctx, str(_yaml(ws, ctx, "t.yaml", lambda s: s.replace("stop_time: 20.0",
                                                                                     "stop_time: 1e300"))))[:-2],
         text="stop time 1e\\+300 s is too long"),
    Case("stop_time 1e20 in an SSD", "one-line",
         lambda ws, ctx: _run(ctx, str(_rewrite_ssp(ctx, ws / "t.ssp", lambda s: re.sub(
             r'stopTime="[^"]*"', 'stopTime="1e20"', s, count=1))))[:-2],
         text="stop time 1e\\+20 s is too long"),
    Case("plan --stop 1e20 (too long, not 'not a multiple')", "one-line",
         lambda ws, ctx: ["plan", "pendulum-ffb", "--build-dir", str(ctx.build), "--stop", "1e20"],
         text="stop time 1e\\+20 s is too long"),
    Case("ssc:BaseUnit factor=\"0\" in an SSD", "one-line", _ssd_text(_unit_factor_zero),
         text="BaseUnit factor 0.0 .must be finite and non-zero."),
    Case("sweep spec params: as a list", "one-line", _spec("systems: [pendulum-ffb]\nparams: [1, 2]\n"),
         text="'params' must be a mapping"),
    Case("sweep spec samples: a string", "one-line",
         _spec("systems: [pendulum-ffb]\nparams: {plant.m: '0.1:0.2'}\nsample: lhs\nsamples: many\n"),
         text="samples must be a whole number"),
    Case("sweep spec systems: one name as a string", "one-line", _spec("systems: p\nseeds: 1..2\n"),
         text="unknown system 'p'"),
    Case("sweep spec sets: NaN, refused before any run", "one-line",
         _spec("systems: [pendulum-ffb]\nseeds: 1..2\nstop: 0.01\nsets: {plant.m: .nan}\n"),
         text="set plant.m: value nan is not a number", check=_check_no_sweep_rows),
]


# ---------------------------------------------------------------------- running
def make_context(build: Path) -> Context:
    """The corpus context of a build folder (packs ``pendulum-ffb`` if it is not packed yet)."""
    from fuzzycosim.orchestrator.loader import systems_dir

    ssp = build / "systems" / "pendulum-ffb.ssp"
    if not ssp.exists():
        from fuzzycosim.app import pack_systems

        pack_systems(build, ["pendulum-ffb"])
    return Context(build, ssp, (systems_dir() / "pendulum-ffb.yaml").read_text(), build_crasher(build / "test-fmus"),
                   build_crasher(build / "test-fmus" / "pythonfmu", runtime="pythonfmu"))


def build_crasher(out: Path, runtime: str = "fuzzycosim", fmi_version: str = "2.0") -> Path:
    """The Crasher test FMU (``tests/fmus/crasher``) built into ``out`` (incremental)."""
    import importlib.util

    from fuzzycosim.fmus.builder import FmuSource, build_fmu

    here = ROOT / "tests" / "fmus" / "crasher"
    spec = importlib.util.spec_from_file_location("crasher_model", here / "model.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return build_fmu(FmuSource("crasher", module.CrasherSlave, here), out, runtime=runtime,
                     fmi_version=fmi_version).path


def _limits(fsize: int | None, ignore_sigint: bool = False, group: bool = False) -> Callable[[], None] | None:
    if fsize is None and not ignore_sigint and not group:
        return None

    def pre() -> None:
        if fsize is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes beyond the limit fail with EFBIG
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
        if ignore_sigint:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        if group:
            os.setpgid(0, 0)
    return pre


def _spawn(argv: list[str], ws: Path, tmp: Path, fsize: int | None, log: str = "stderr.txt",
           ignore_sigint: bool = False, group: bool = False) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith("FUZZYCOSIM_")}
    env["TMPDIR"] = str(tmp)
    env["PYTHONPATH"] = str(ROOT)
    err = open(ws.parent / log, "ab")  # noqa: SIM115 - closed by the child's exit
    return subprocess.Popen([sys.executable, "-m", "fuzzycosim", "--workspace", str(ws), *argv], cwd=ws, env=env,
                            stdout=subprocess.DEVNULL, stderr=err, preexec_fn=_limits(fsize, ignore_sigint, group))  # noqa: PLW1509


def _peak_rss_mb(pid: int) -> float:
    """The peak resident memory so far (``VmHWM``; ``ru_maxrss`` would include the parent's
    size at ``fork``) of the process and its descendants (``fuzzycosim run`` simulates in a
    child it supervises, a sweep its local workers): the largest of them, MB."""
    peak = 0.0
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                peak = int(line.split()[1]) / 1024
        for task in Path(f"/proc/{pid}/task").iterdir():
            for child in (task / "children").read_text().split():
                peak = max(peak, _peak_rss_mb(int(child)))
    except (OSError, ValueError, IndexError):
        pass
    return peak


def _wait(p: subprocess.Popen, timeout: float) -> tuple[int, float]:
    """Wait for the child (killing it after ``timeout`` s); return its status and peak RSS (MB)."""
    t_end = time.monotonic() + timeout
    peak = 0.0
    while True:
        peak = max(peak, _peak_rss_mb(p.pid))
        pid, status = os.waitpid(p.pid, os.WNOHANG)
        if pid:
            p.returncode = os.waitstatus_to_exitcode(status)
            return p.returncode, peak
        if time.monotonic() > t_end:
            p.kill()
        time.sleep(0.01)


def _wait_for_running(ws: Path, marker: str, timeout: float = 120.0) -> bool:
    """Wait until ``marker`` (a ``run.json``) says ``running`` and its ``results.csv`` has rows
    (initialization, which may compile the model kernels on a machine's first run, is over)."""
    t_end = time.monotonic() + timeout
    sweep = Path(marker).name == "sweep.json"  # a sweep: its journal holds a finished run
    rows = ws / Path(marker).parent / ("rows.jsonl" if sweep else "results.csv")
    while time.monotonic() < t_end:
        try:
            if json.loads((ws / marker).read_text()).get("status") == "running" and rows.exists():
                with open(rows, "rb") as fh:
                    if fh.read().count(b"\n") >= (1 if sweep else 3):  # header, t = 0 and the first step
                        time.sleep(0.3)  # a few more steps recorded
                        return True
        except (OSError, ValueError):
            pass
        time.sleep(0.05)
    return False


def run_case(case: Case, ctx: Context, root: Path, timeout: float = 240.0) -> Outcome:
    """Run one case in ``root/<case>``; return whether it held and why not."""
    folder = root / re.sub(r"[^A-Za-z0-9]+", "-", case.name).strip("-")
    shutil.rmtree(folder, ignore_errors=True)
    ws, tmp = folder / "ws", folder / "tmp"
    ws.mkdir(parents=True)
    tmp.mkdir()
    argv = case.make(ws, ctx)
    if case.tmpfs is not None:
        (ws / "full").mkdir()
        mount = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={case.tmpfs}", "tmpfs", str(ws / "full")],
                               capture_output=True, text=True, check=False)
        if mount.returncode != 0:
            return Outcome(case.name, True, [], 0, "", 0.0, 0.0,
                           skipped=f"cannot mount a tmpfs: {mount.stderr.strip() or mount.returncode}")
    try:
        return _run_prepared(case, ctx, folder, ws, tmp, argv, timeout)
    finally:
        if case.tmpfs is not None:
            subprocess.run(["umount", "-l", str(ws / "full")], capture_output=True, check=False)


def _run_prepared(case: Case, ctx: Context, folder: Path, ws: Path, tmp: Path, argv: list[str],
                  timeout: float) -> Outcome:
    t0 = time.perf_counter()
    reasons: list[str] = []
    first = None
    if case.concurrent:
        first_argv = case.first(ctx) if case.first else _run(ctx, "pendulum-ffb", "--stop", "60")
        first = _spawn(first_argv, ws, tmp, None, "first-stderr.txt")
        if not _wait_for_running(ws, case.first_marker):
            reasons.append("the first run did not start")
    p = _spawn(argv, ws, tmp, case.fsize, ignore_sigint=case.ignore_sigint, group=case.group_signal)
    if case.signal_after is not None:
        sig, marker = case.signal_after
        if _wait_for_running(ws, marker):
            if case.group_signal:
                os.killpg(p.pid, sig)
            else:
                p.send_signal(sig)
        else:
            reasons.append("the run did not start")
    if case.kill_helpers_after is not None:
        if not _wait_for_running(ws, case.kill_helpers_after):
            reasons.append("the command did not start")
        pids = [int(x) for x in (ws / "helpers.pid").read_text().split()]
        os.kill(pids[0], signal.SIGKILL)  # the first helper (the scheduler) is lost
    rc, rss = _wait(p, timeout)
    if case.kill_helpers_after is not None:
        for pid in [int(x) for x in (ws / "helpers.pid").read_text().split()]:
            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
    if first is not None:
        first.send_signal(signal.SIGTERM)
        _wait(first, 30)
    if case.then is not None:  # a later command, whose start clears what the case left behind
        _wait(_spawn(case.then(ctx), ws, tmp, None, "then-stderr.txt"), timeout)
    seconds = time.perf_counter() - t0
    stderr = (folder / "stderr.txt").read_text(errors="replace") if (folder / "stderr.txt").exists() else ""
    if rc != case.rc:
        reasons.append(f"exit status {rc}, expected {case.rc}")
    if "Traceback" in stderr:
        reasons.append("a traceback")
    msg = [line for line in stderr.splitlines() if line.startswith("fuzzycosim:")]
    if case.rc == 2 and (len(msg) != 1 or not msg[0].startswith("fuzzycosim: error: ")):
        reasons.append(f"not one error line: {msg!r}")
    if case.text and not re.search(case.text, stderr):
        reasons.append(f"error text does not match {case.text!r}")
    extra = sorted(x.name for x in folder.iterdir()) if folder.exists() else []
    stray = [x for x in extra if x not in ("ws", "tmp", "stderr.txt", "first-stderr.txt", "then-stderr.txt",
                                    "InvertedPendulum.fmu", "cluster-stderr.txt", "worker")]
    if stray:
        reasons.append(f"written outside the workspace: {stray}")
    for a in case.absent:
        if Path(a).exists():
            reasons.append(f"{a} was written")
            Path(a).unlink()
    left = list(tmp.iterdir())
    if left:
        reasons.append(f"temporary folders left: {[x.name for x in left][:3]}")
    if rss > case.max_rss_mb:
        reasons.append(f"peak memory {rss:.0f} MB > {case.max_rss_mb:.0f} MB")
    if case.check is not None:
        problem = case.check(ws)
        if problem:
            reasons.append(problem)
    return Outcome(case.name, not reasons, reasons, rc, stderr.strip(), rss, seconds)
