"""A catalogue of bad inputs and faults, tried as a user would, with the outcome of each.

Run ``python -m benchmarks.bad_inputs [--markdown]``. Every case runs the real
command (``python -m workflows.cli``) in a fresh folder and records its exit code,
the first line it printed on stderr, the files it left and whether that is what
the documentation promises (``workflows/exit_codes.py``: bad input exits 2 with one
line naming a key or a file and leaves no run folder; a fault stops cleanly).
Another loopdem tree can be tried with ``PYTHONPATH=/path/to/tree``. The cases
take about 6 minutes on 2 cores; CI's slow tier runs them
(``tests/test_bad_inputs.py``) and ``docs/guide/benchmarks.md`` shows the table.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
#: configs/tests/contact_only.yaml on 40 particles, 0.05 strain
SCENE = {
    **yaml.safe_load((ROOT / "configs" / "tests" / "contact_only.yaml").read_text()),
    "name": "cat",
    "particles": {"n": 40, "area_fraction": 0.75},
    "run": {"strain": 0.05},
    "observers": [{"type": "rheology", "every": 0.005}],
}
BOMB = "\n".join(
    ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    + [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 9)}]" for k in range(1, 9)]
)
WATCHER = """from framework.observer import Observer
class Boom(Observer):
    def on_sample(self, snapshot):
        if snapshot.strain > 0.02:
            raise RuntimeError("boom")
"""


@dataclass
class Outcome:
    """What one case gave."""

    code: int | None
    line: str
    files: str
    ok: bool


def command(*args: str) -> list[str]:
    return [sys.executable, "-m", "workflows.cli", *args]


def default_sigint() -> None:
    """Give the child the default SIGINT (a shell starts background jobs with it ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def run(folder: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join(p for p in (os.environ.get("PYTHONPATH", ""), str(folder)) if p),
    )
    return subprocess.run(
        command(*args),
        preexec_fn=default_sigint,
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def scene_file(folder: Path, name: str = "scene.yaml", text: str | None = None, **changes) -> Path:
    path = folder / name
    path.write_text(text if text is not None else yaml.safe_dump({**SCENE, **changes}))
    return path


def first_line(stderr: str) -> str:
    lines = [x for x in stderr.splitlines() if x.strip() and not x.startswith("loopdem: warning")]
    return lines[0] if lines else ""


def clean_error(result: subprocess.CompletedProcess, folder: Path, out: str = "out") -> bool:
    lines = [x for x in result.stderr.splitlines() if x.strip()]
    return (
        result.returncode == 2
        and len(lines) == 1
        and "Traceback" not in result.stderr
        and not (folder / out).exists()
    )


def listing(folder: Path) -> str:
    if not folder.exists():
        return "(no folder)"
    return ", ".join(sorted(p.name for p in folder.iterdir())) or "(empty folder)"


def refusal(result: subprocess.CompletedProcess, folder: Path) -> Outcome:
    """The outcome of a command that must refuse its input: exit 2, one line, no ``out`` folder."""
    return Outcome(
        result.returncode,
        first_line(result.stderr),
        listing(folder / "out"),
        clean_error(result, folder),
    )


def bad_scene(text: str | bytes, *extra: str) -> Callable[[Path], Outcome]:
    """A scene file that `run` must refuse with exit 2 and no folder."""

    def case(folder: Path) -> Outcome:
        path = folder / "scene.yaml"
        path.write_bytes(text.encode() if isinstance(text, str) else text)
        result = run(folder, "run", str(path), "--out", "out", "--no-progress", *extra)
        return refusal(result, folder)

    return case


def bad_validate(text: str | bytes, *extra: str) -> Callable[[Path], Outcome]:
    """A scene file that `validate` must refuse (exit 2, not 'valid')."""

    def case(folder: Path) -> Outcome:
        path = folder / "scene.yaml"
        path.write_bytes(text.encode() if isinstance(text, str) else text)
        result = run(folder, "validate", str(path), *extra)
        ok = clean_error(result, folder) and "valid" not in result.stdout
        return Outcome(result.returncode, first_line(result.stderr), "-", ok)

    return case


def dump(**changes) -> str:
    return yaml.safe_dump({**SCENE, **changes})


INFINITE_STRESS = dump(control={"type": "stress", "stress": "INF"}).replace(
    "stress: INF", "stress: .inf"
)


def start_until(folder: Path, args: list[str], ready: Callable[[], bool]) -> subprocess.Popen:
    """Start ``loopdem ARGS`` in ``folder`` and wait (at most 120 s) until ``ready()``."""
    process = subprocess.Popen(
        command(*args),
        preexec_fn=default_sigint,
        cwd=folder,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while not ready() and time.monotonic() < deadline:
        time.sleep(0.05)
    return process


def while_running(*args: str) -> Callable[[Path], Outcome]:
    """A second command into the folder of a run that is going on: refused naming its PID."""

    def case(folder: Path) -> Outcome:
        scene = scene_file(folder, run={"strain": 50.0})
        rows = folder / "out" / "rheology.csv"
        first = start_until(
            folder, ["run", str(scene), "--out", "out", "--no-progress"], rows.exists
        )
        try:
            second = run(folder, *[str(scene) if a == "SCENE" else a for a in args])
        finally:
            first.send_signal(signal.SIGINT)
            first.wait(timeout=60)
        ok = second.returncode == 2 and f"PID {first.pid}" in second.stderr
        return Outcome(second.returncode, first_line(second.stderr), listing(folder / "out"), ok)

    return case


def killed_run(folder: Path, marker: str, strain: float = 0.3) -> None:
    scene = scene_file(folder, run={"strain": strain})
    process = subprocess.Popen(
        preexec_fn=default_sigint,
        args=command("run", str(scene), "--out", "out", "--no-progress"),
        cwd=folder,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while not (folder / "out" / marker).exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()


def damaged_checkpoint(both: bool) -> Callable[[Path], Outcome]:
    """Damage the final checkpoint (and with ``both`` the previous one too), then resume.

    The first run goes to its end with a checkpoint every 0.015 of strain, so it leaves
    ``checkpoint.npz`` (at 0.05) and ``checkpoint.prev.npz`` (at 0.045) whatever the
    machine's load (no wall clock is involved); with only ``checkpoint.npz`` damaged the
    resume continues from the previous one to the end.
    """

    def case(folder: Path) -> Outcome:
        scene = scene_file(folder, run={"strain": 0.05, "checkpoints": {"strain_fraction": 0.3}})
        first = run(folder, "run", str(scene), "--out", "out", "--no-progress")
        left = [
            n for n in ("checkpoint.npz", "checkpoint.prev.npz") if (folder / "out" / n).is_file()
        ]
        if first.returncode != 0 or len(left) != 2:
            line = f"the first run (exit {first.returncode}) left {left or 'no checkpoint'}"
            return Outcome(first.returncode, line, listing(folder / "out"), False)
        names = ["checkpoint.npz", "checkpoint.prev.npz"] if both else ["checkpoint.npz"]
        for name in names:
            path = folder / "out" / name
            path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
        result = run(folder, "run", "--resume", "out", "--no-progress")
        if both:
            ok = result.returncode == 2 and all(n in result.stderr for n in names)
        else:
            resumed = "resuming" in result.stdout  # from 0.045: the run had more to do
            ok = result.returncode == 0 and "checkpoint.prev.npz" in result.stderr and resumed
        line = first_line(result.stderr) if both else result.stderr.strip().splitlines()[0]
        return Outcome(result.returncode, line, listing(folder / "out"), ok)

    return case


def overwrite_leftovers(folder: Path) -> Outcome:
    logs = scene_file(folder, "logs.yaml", observers=[*SCENE["observers"], {"type": "mcap"}])
    run(folder, "run", str(logs), "--out", "out", "--no-progress")
    plain = scene_file(folder)
    result = run(folder, "run", str(plain), "--out", "out", "--no-progress", "--overwrite")
    wrote = [x for x in result.stdout.splitlines() if x.startswith("wrote:")]
    ok = not (folder / "out" / "run.mcap").exists() and wrote and "run.mcap" not in wrote[0]
    return Outcome(result.returncode, wrote[0] if wrote else "", listing(folder / "out"), bool(ok))


def sweep_yaml(folder: Path, strain: float) -> Path:
    """A two-point sweep of the catalogue's scene to ``strain``."""
    path = folder / "sweep.yaml"
    data = {
        "name": "s",
        "scene": {**SCENE, "run": {"strain": strain}},
        "grid": {"control.stress": [1.0, 3.0]},
        "analysis": {"transient": 0.01, "blocks": 2},
    }
    path.write_text(yaml.safe_dump(data))
    return path


def two_sweeps(folder: Path) -> Outcome:
    """A second sweep on the --out of a live one: refused at once naming it; the first unharmed."""
    sweep = sweep_yaml(folder, 50.0)
    points = folder / "out" / "points"
    first = start_until(
        folder,
        ["sweep", str(sweep), "--out", "out", "--no-progress"],
        lambda: bool(list(points.glob("*/rheology.csv"))),
    )
    try:
        started = time.monotonic()
        second = run(folder, "sweep", str(sweep), "--out", "out", "--no-progress")
        seconds = time.monotonic() - started
        alive = first.poll() is None
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=120)
    ok = second.returncode == 2 and f"PID {first.pid} on host" in second.stderr and alive
    line = f"{first_line(second.stderr)} ({seconds:.1f} s; the first still running: {alive})"
    return Outcome(second.returncode, line, listing(folder / "out"), ok)


def foreign_lock(*args: str) -> Callable[[Path], Outcome]:
    """A lock left in the folder by a process on another host: refused, naming --break-lock."""

    def case(folder: Path) -> Outcome:
        scene = scene_file(folder)
        sweep = sweep_yaml(folder, 0.02)
        if "--resume" in args:  # a run folder to resume
            run(folder, "run", str(scene), "--out", "out", "--no-progress", "--walltime", "1")
        (folder / "out").mkdir(exist_ok=True)
        stale = {"host": "elsewhere", "pid": 4242, "started": "2024-05-01T10:00:00"}
        (folder / "out" / ".loopdem.lock").write_text(json.dumps(stale))
        given = [str(scene) if a == "SCENE" else str(sweep) if a == "SWEEP" else a for a in args]
        result = run(folder, *given)
        ok = result.returncode == 2 and "--break-lock" in result.stderr
        return Outcome(result.returncode, first_line(result.stderr), listing(folder / "out"), ok)

    return case


def killed_sweep_lock(folder: Path) -> Outcome:
    """A lock left by a killed sweep on this host: taken over with a message."""
    (folder / "out").mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)  # fmt: skip
    stale = {"host": socket.gethostname(), "pid": int(dead.stdout), "started": "yesterday"}
    (folder / "out" / ".loopdem.lock").write_text(json.dumps(stale))
    result = run(folder, "sweep", str(sweep_yaml(folder, 0.02)), "--out", "out", "--no-progress")
    ok = result.returncode == 0 and "took over the lock" in result.stderr
    line = next(
        (x for x in result.stderr.splitlines() if "took over" in x), first_line(result.stderr)
    )
    return Outcome(result.returncode, line[:150], listing(folder / "out"), ok)


FULL_DISK = """import errno, sys
import numpy as np
real, calls = np.savez, []
def savez(handle, **arrays):
    calls.append(1)
    if len(calls) < 3:
        return real(handle, **arrays)
    handle.write(b"PK half a checkpoint")
    raise OSError(errno.ENOSPC, "No space left on device")
np.savez = savez
from workflows.cli import main
sys.exit(main(sys.argv[1:]))
"""


def full_disk(folder: Path) -> Outcome:
    """The disk fills at the third checkpoint (ENOSPC injected into the writer)."""
    (folder / "full_disk.py").write_text(FULL_DISK)
    observers = [*SCENE["observers"], {"type": "mcap", "every": 0.005}]
    scene = scene_file(folder, observers=observers)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [os.environ.get("PYTHONPATH")])))
    result = subprocess.run(
        [sys.executable, "full_disk.py", "run", str(scene), "--out", "out", "--no-progress"],
        cwd=folder, capture_output=True, text=True, timeout=300, env=env,
    )  # fmt: skip
    out = folder / "out"
    listed = json.loads((out / "manifest.json").read_text())["files"]
    left = [p.name for p in out.iterdir() if p.name.endswith(".tmp") or p.name == ".loopdem.lock"]
    resumed = run(folder, "run", "--resume", "out", "--no-progress")
    ok = (
        result.returncode == 74
        and "no space left on the device" in result.stderr
        and not left
        and all((out / name).exists() for name in listed)
        and resumed.returncode == 0
    )
    return Outcome(result.returncode, first_line(result.stderr), listing(out), ok)


def extend_finished(folder: Path) -> Outcome:
    """A finished run extended with --resume --strain: said to be bit-identical to a fresh run."""
    scene = scene_file(folder)
    run(folder, "run", str(scene), "--out", "out", "--no-progress")
    result = run(folder, "run", "--resume", "out", "--strain", "0.1", "--no-progress")
    line = next((x for x in result.stdout.splitlines() if "extending" in x), "")
    ok = result.returncode == 0 and "bit-identical" in line
    return Outcome(result.returncode, line, listing(folder / "out"), ok)


def large_size_ratio(folder: Path) -> Outcome:
    """size_ratio 12: valid, with a warning of its cost."""
    particles = {"n": 400, "area_fraction": 0.3, "size_ratio": 12.0}
    result = run(folder, "validate", str(scene_file(folder, particles=particles)))
    ok = result.returncode == 0 and "warning: particles.size_ratio 12 is above 10" in result.stderr
    return Outcome(result.returncode, result.stderr.strip()[:150], "-", ok)


def plain_help(folder: Path) -> Outcome:
    """--help of the command and its subcommands: plain text."""
    texts = [run(folder, *c, "--help").stdout for c in ([], ["run"], ["sweep"])]
    ok = all(t.strip() and "``" not in t for t in texts)
    return Outcome(0, texts[0].splitlines()[-1] if texts[0] else "", "-", ok)


def observer_raises(folder: Path) -> Outcome:
    (folder / "watcher.py").write_text(WATCHER)
    observers = [
        *SCENE["observers"],
        {"type": "mcap", "every": 0.005},
        {"type": "custom", "path": "watcher:Boom", "every": 0.005},
    ]
    scene = scene_file(folder, observers=observers)
    result = run(folder, "run", str(scene), "--out", "out", "--no-progress")
    lines = [x for x in result.stderr.splitlines() if x.strip()]
    csv_rows = (folder / "out" / "rheology.csv").read_text().count("\n") - 1
    log = subprocess.run(
        command("info", "out/run.mcap"), cwd=folder, capture_output=True, text=True
    ).stdout
    ok = (
        result.returncode == 5
        and len(lines) == 1
        and "failed at strain" in lines[0]
        and "in observer Boom" in lines[0]
        and f"samples   {csv_rows}," in log  # every log ends at the same sample
    )
    return Outcome(result.returncode, first_line(result.stderr), listing(folder / "out"), ok)


def unwritable_out(folder: Path) -> Outcome:
    scene = scene_file(folder)
    target = "/proc/self/loopdem-run"
    result = run(folder, "run", str(scene), "--out", target, "--no-progress")
    ok = result.returncode == 2 and target in result.stderr and "Traceback" not in result.stderr
    return Outcome(result.returncode, first_line(result.stderr), "-", ok)


def broken_pipe(folder: Path) -> Outcome:
    scene = scene_file(folder, observers=[{"type": "mcap", "every": 0.01}])
    run(folder, "run", str(scene), "--out", "out", "--no-progress")
    process = subprocess.Popen(
        preexec_fn=default_sigint,
        args=command("info", "out/run.mcap"),
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    process.stdout.close()
    _, stderr = process.communicate(timeout=120)
    text = stderr.decode()
    ok = text == "" and process.returncode in (0, 141)
    return Outcome(process.returncode, first_line(text) or "(nothing)", "-", ok)


def set_key(setting: str, expect: int) -> Callable[[Path], Outcome]:
    def case(folder: Path) -> Outcome:
        scene = scene_file(folder)
        result = run(folder, "validate", str(scene), "--set", setting)
        if expect == 0:
            ok = result.returncode == 0
            line = "valid" if ok else first_line(result.stderr)
        else:
            ok = clean_error(result, folder)
            line = first_line(result.stderr)
        return Outcome(result.returncode, line, "-", ok)

    return case


def set_on_run(setting: str) -> Callable[[Path], Outcome]:
    def case(folder: Path) -> Outcome:
        scene = scene_file(folder)
        result = run(folder, "run", str(scene), "--out", "out", "--set", setting)
        return refusal(result, folder)

    return case


def directory_as(*args: str) -> Callable[[Path], Outcome]:
    def case(folder: Path) -> Outcome:
        (folder / "a_folder").mkdir()
        result = run(folder, *args, "a_folder")
        ok = clean_error(result, folder) and "does not exist" not in result.stderr
        return Outcome(result.returncode, first_line(result.stderr), "-", ok)

    return case


def lfdem_cut(folder: Path) -> Outcome:
    from framework.configuration_files import write_lfdem_configuration
    from framework.packing import random_packing

    path = folder / "start.dat"
    write_lfdem_configuration(path, random_packing(40, 0.75, seed=2))
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:20] + [lines[20][:20]]) + "\n")
    scene = scene_file(folder, particles={"file": "start.dat"})
    result = run(folder, "run", str(scene), "--out", "out")
    ok = clean_error(result, folder) and "usecols" not in result.stderr
    return Outcome(result.returncode, first_line(result.stderr), listing(folder / "out"), ok)


def _cpu_seconds(pid: int) -> float | None:
    """CPU seconds (user + system) process ``pid`` has used, from /proc (None elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def packing_sigint(folder: Path) -> Outcome:
    """Ctrl-C in a packing build: exit 130 within 1.5 CPU seconds of the process.

    The latency that matters is the work the process does after the signal (it once
    ignored Ctrl-C for minutes of CPU), so it is counted in the process's own CPU
    time where /proc has it: on a loaded machine the wall clock adds the time the
    process waited for a core.
    """
    scene = scene_file(folder, particles={"n": 200000, "area_fraction": 0.82})
    process = subprocess.Popen(
        preexec_fn=default_sigint,
        args=command("validate", str(scene)),
        cwd=folder,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(5.0)  # imports, then into the build
    sent, cpu_sent = time.monotonic(), _cpu_seconds(process.pid)
    process.send_signal(signal.SIGINT)
    cpu_last = cpu_sent
    while process.poll() is None and time.monotonic() - sent < 300:
        cpu_last = _cpu_seconds(process.pid) or cpu_last
        time.sleep(0.01)
    _, stderr = process.communicate(timeout=300)
    latency = time.monotonic() - sent
    if cpu_sent is None or cpu_last is None:
        spent, clock = latency, "s"
    else:
        spent, clock = cpu_last - cpu_sent, "CPU s"
    ok = process.returncode == 130 and spent < 1.5
    line = f"{first_line(stderr)} ({spent:.2f} {clock}, {latency:.2f} s after SIGINT)"
    return Outcome(process.returncode, line, "-", ok)


def sweep_text(text: str) -> Callable[[Path], Outcome]:
    """A sweep file that `loopdem sweep` must refuse with exit 2 and no folder."""

    def case(folder: Path) -> Outcome:
        path = folder / "sweep.yaml"
        path.write_text(text)
        result = run(folder, "sweep", str(path), "--out", "out", "--no-progress")
        return refusal(result, folder)

    return case


def sweep_file(changes: dict, drop: str | None = None) -> Callable[[Path], Outcome]:
    """A small inline sweep with ``changes`` (and without the key ``drop``)."""
    data = {
        "name": "s",
        "scene": SCENE,
        "grid": {"control.stress": [1.0, 3.0]},
        "analysis": {"transient": 0.01, "blocks": 2},
        **changes,
    }
    if drop:
        del data[drop]
    return sweep_text(yaml.safe_dump(data))


def fits_json(folder: Path) -> Outcome:
    table = ROOT / "tests" / "data" / "sweep_results_small.csv"
    (folder / "results.csv").write_text("\n".join(table.read_text().splitlines()[:4]) + "\n")
    result = run(folder, "figures", str(folder), "--out", "figs")

    def strict(constant: str) -> None:
        raise ValueError(constant)

    try:
        json.loads((folder / "figs" / "fits.json").read_text(), parse_constant=strict)
        ok, line = result.returncode == 0, "fits.json is strict JSON"
    except (ValueError, OSError) as error:
        ok, line = False, f"fits.json is not JSON: {error}"
    return Outcome(result.returncode, line, "-", ok)


def killed_before_checkpoint(folder: Path) -> Outcome:
    killed_run(folder, "scene.resolved.yaml")
    result = run(folder, "run", "--resume", "out", "--no-progress")
    ok = result.returncode == 0 and "starting again from its scene" in result.stderr
    return Outcome(
        result.returncode,
        first_line(result.stderr) or result.stderr.strip()[:120],
        listing(folder / "out"),
        ok,
    )


def killed_quickstart(folder: Path) -> Outcome:
    quick = yaml.safe_load((ROOT / "configs" / "quickstart.yaml").read_text())
    quick.update(particles={"n": 40, "area_fraction": 0.78}, run={"strain": 0.2})
    scene = scene_file(folder, text=yaml.safe_dump(quick))
    process = subprocess.Popen(
        preexec_fn=default_sigint,
        args=command("run", str(scene), "--out", "out", "--no-progress"),
        cwd=folder,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while not (folder / "out" / "rheology.csv").exists() and time.monotonic() < deadline:
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    rows = (folder / "out" / "rheology.csv").read_text().count("\n") - 1
    result = run(folder, "run", "--resume", "out", "--no-progress")
    return Outcome(
        result.returncode,
        f"{rows} row(s) on disk at the kill; resume exit {result.returncode}",
        listing(folder / "out"),
        result.returncode == 0,
    )


def stale_lock(folder: Path) -> Outcome:
    killed_run(folder, "checkpoint.npz")
    result = run(folder, "run", "--resume", "out", "--no-progress")
    ok = result.returncode == 0 and "took over the lock" in result.stderr
    return Outcome(
        result.returncode, result.stderr.strip().splitlines()[0][:120], listing(folder / "out"), ok
    )


CASES: list[tuple[str, Callable[[Path], Outcome]]] = [
    (
        "two runs into one --out",
        while_running("run", "SCENE", "--out", "out", "--overwrite", "--set", "seed=7"),
    ),
    ("--resume of a folder being written", while_running("run", "--resume", "out")),
    (
        "alias bomb in a custom observer's options (run)",
        bad_scene(
            BOMB
            + "\n"
            + dump(
                observers=[{"type": "custom", "path": "x:Y", "options": {"v": "ANCHOR"}}]
            ).replace("ANCHOR", "*a8")
        ),
    ),
    ("alias bomb (validate)", bad_validate(BOMB + "\n" + dump())),
    ("--resume with a truncated checkpoint.npz", damaged_checkpoint(both=False)),
    ("--resume with both checkpoints damaged", damaged_checkpoint(both=True)),
    ("--overwrite of a folder with a previous run.mcap", overwrite_leftovers),
    ("non-UTF-8 scene (run)", bad_scene(dump().replace("cat", "caf\u00e9").encode("latin-1"))),
    ("non-UTF-8 scene (validate)", bad_validate(dump().encode("utf-16"))),
    ("an observer that raises in on_sample", observer_raises),
    ("unwritable --out", unwritable_out),
    ("`loopdem info` into a closed pipe", broken_pipe),
    (
        "--set models.linear_spring_contact.kn=3000",
        set_key("models.linear_spring_contact.kn=3000", 0),
    ),
    ("--set models.7.kn=1", set_on_run("models.7.kn=1")),
    ("--set seed.x=1", set_on_run("seed.x=1")),
    ("--set control.stress=[", set_on_run("control.stress=[")),
    (
        "validate: custom observer that does not import",
        bad_validate(dump(observers=[{"type": "custom", "path": "nowhere.watch:W"}])),
    ),
    (
        "validate: particle file that does not exist",
        bad_validate(dump(particles={"file": "missing.npz"})),
    ),
    ("validate: stress: .inf", bad_validate(INFINITE_STRESS)),
    ("run: stress: .inf", bad_scene(INFINITE_STRESS)),
    ("duplicate key in a scene", bad_scene(dump() + "seed: 2\n")),
    (
        "n: 10000000 with lubrication (memory)",
        bad_validate(
            dump(
                particles={"n": 10_000_000, "area_fraction": 0.75},
                models=[*SCENE["models"], {"type": "lubrication"}],
            )
        ),
    ),
    ("Ctrl-C during the packing build (N = 200000)", packing_sigint),
    ("a folder given as the scene", directory_as("run")),
    ("a folder given to loopdem info", directory_as("info")),
    ("LF_DEM file cut mid-line", lfdem_cut),
    ("sweep: grid: {}", sweep_file({"grid": {}})),
    ("sweep: no analysis section", sweep_file({}, drop="analysis")),
    ("sweep: alias bomb", sweep_text(BOMB + "\nname: s\n")),
    ("sweep: duplicate key", sweep_text("name: s\nname: t\n")),
    ("figures: fits.json of a table too small to fit", fits_json),
    ("SIGKILL before the first checkpoint, then --resume", killed_before_checkpoint),
    ("quickstart observers, SIGKILL, then --resume", killed_quickstart),
    ("stale lock of a killed run, then --resume", stale_lock),
    ("scene file of 2 MB", bad_scene("# x\n" * 500_000 + dump())),
    ("nesting 200 levels deep", bad_scene(dump() + "extra: " + "[" * 200 + "]" * 200 + "\n")),
    ("recursive alias", bad_scene(dump() + "extra: &r [*r]\n")),
    ("empty scene file", bad_scene("")),
    ("a scene that is a list", bad_scene("- 1\n- 2\n")),
    ("unknown key", bad_scene(dump(particles={"n": 40, "area_fraction": 0.75, "radius": 1}))),
    (
        "size_ratio: 1.0e+300",
        bad_scene(dump(particles={"n": 40, "area_fraction": 0.75, "size_ratio": 1e300})),
    ),
    ("particle file that is garbage", bad_scene(dump(particles={"file": "scene.yaml"}))),
    ("--walltime abc", bad_scene(dump(), "--walltime", "abc")),
    ("--resume of a folder that is no run", directory_as("run", "--resume")),
    ("two sweeps on one --out", two_sweeps),
    ("sweep: lock of a killed sweep on this host", killed_sweep_lock),
    ("sweep: lock left on another host", foreign_lock("sweep", "SWEEP", "--out", "out")),
    ("--resume: lock left on another host", foreign_lock("run", "--resume", "out")),
    ("full disk at a checkpoint (ENOSPC), then --resume", full_disk),
    ("--resume --strain of a finished run", extend_finished),
    ("size_ratio: 12 (validate)", large_size_ratio),
    ("--help", plain_help),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    parser.add_argument("--only", help="run the cases whose name contains this")
    args = parser.parse_args()
    rows = []
    for name, case in CASES:
        if args.only and args.only not in name:
            continue
        with tempfile.TemporaryDirectory() as folder:
            try:
                outcome = case(Path(folder))
            except Exception as error:  # noqa: BLE001 - a case that breaks is a failing case
                outcome = Outcome(None, f"case failed: {type(error).__name__}: {error}", "-", False)
        rows.append((name, outcome))
        print(
            f"{'pass' if outcome.ok else 'FAIL'}  {outcome.code}  {name}: {outcome.line[:150]}",
            flush=True,
        )
    passed = sum(o.ok for _, o in rows)
    print(f"# {passed} of {len(rows)} pass")
    if args.markdown:
        print("\n| input | exit | message | files left | pass |\n| --- | --- | --- | --- | --- |")
        for name, o in rows:
            line = o.line.replace("|", "\\|")[:160]
            print(f"| {name} | {o.code} | {line} | {o.files} | {'yes' if o.ok else 'no'} |")


if __name__ == "__main__":
    main()
