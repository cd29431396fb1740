"""The command line as a careless or unlucky user meets it (issue 11), run in a subprocess each time.

Every case checks the exit code (0 done, 2 bad input, 3 the run did not finish, 130
interrupted), the message, that no traceback is shown, and the files on disk
before and after. A strict JSON parser reads every JSON the command prints or
writes. Runs are short (one or two periods at N = 11) so the module takes a
couple of minutes.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fem_rod.io.results import read_result
from tests.conftest import REPO, SCENES, assert_names, fem_rod_in_this_process

NOMINAL = str(SCENES / "nominal.toml")
QUICK = ["--periods", "1", "--set", "N=11", "--quiet"]    # about 0.3 s of solving


def fem_rod(*args, env=None, timeout=300, cwd=None, fresh=False):
    """Run ``fem-rod ARGS`` (``fresh``: in a fresh interpreter, as a user's shell does, else through the
    same ``main`` in this one, a second cheaper a call); no traceback may reach the user."""
    if not fresh:
        return fem_rod_in_this_process(*args, env=env, cwd=cwd)
    full_env = {**os.environ, **(env or {})}
    done = subprocess.run([sys.executable, "-m", "fem_rod", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=full_env, cwd=cwd or REPO)
    assert "Traceback" not in done.stderr, done.stderr
    return done


def strict_json(text: str):
    """json.loads that refuses NaN, Infinity and -Infinity (what a strict parser does)."""
    def refuse(constant):
        raise AssertionError(f"not strict JSON: bare {constant}")
    return json.loads(text, parse_constant=refuse)


def snapshot(folder: Path) -> dict:
    """{relative path: (size, mtime)} of every file below ``folder``."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def scene_file(tmp_path, text: bytes | str, name="scene.toml") -> Path:
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


# --- 1. a finished result is never thrown away -------------------------------------------------------

@pytest.mark.parametrize("kind", ["file", "under a file", "/dev/null", "/proc"])
def test_out_that_cannot_be_a_folder_is_refused_before_the_solve(tmp_path, kind):
    existing = tmp_path / "notes.txt"
    existing.write_text("my notes\n")
    out = {"file": existing, "under a file": existing / "run", "/dev/null": Path("/dev/null"),
           "/proc": Path("/proc/fem-rod-out")}[kind]
    started = time.perf_counter()
    done = fem_rod("run", NOMINAL, "--out", out, *QUICK)
    assert done.returncode == 2
    assert_names(done.stderr, out, "--out")
    assert time.perf_counter() - started < 30            # refused before any solve
    assert existing.read_text() == "my notes\n" and sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def _mount_tmpfs(target: Path, options: str) -> bool:
    target.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        return False
    return subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(target)],
                          capture_output=True).returncode == 0


def test_read_only_out_is_refused_before_the_solve(tmp_path):
    folder = tmp_path / "readonly"
    if not _mount_tmpfs(folder, "ro,size=64k"):
        folder.mkdir(exist_ok=True)
        folder.chmod(0o555)
        if os.access(folder, os.W_OK):
            pytest.skip("cannot make a read-only folder here (root without mount)")
    try:
        done = fem_rod("run", NOMINAL, "--out", folder / "run", *QUICK)
        assert done.returncode == 2
        assert_names(done.stderr, folder / "run", "--out")
    finally:
        subprocess.run(["umount", str(folder)], capture_output=True)


def _assert_rescued(done, tmp_path, out: Path):
    """A run whose results could not be written: summary printed, path named, fallback readable."""
    assert done.returncode == 3, done.stderr
    data = strict_json(done.stdout)
    assert data["status"] == "completed" and data["out"] is None and data["stride"] is not None
    assert str(out) in done.stderr and "No space left on device" in done.stderr
    rescued = Path(data["rescued_to"])
    assert rescued.parent == tmp_path / "tmp" and str(rescued) in done.stderr
    scene, traj, attrs = read_result(rescued)
    assert attrs["metrics"]["stride"] == data["stride"] and traj.t[-1] == pytest.approx(2.0)
    assert not (out / "result.npz").exists() and not list(out.glob(".result.npz.tmp-*"))


@pytest.mark.slow
def test_disk_full_at_the_end_keeps_the_summary_and_saves_to_a_fallback(tmp_path):
    """A real full disk: a 256 kB tmpfs cannot take the 1.4 MB result.npz (skipped where mounting is not allowed)."""
    small = tmp_path / "small"
    if not _mount_tmpfs(small, "size=256k"):
        pytest.skip("cannot mount a tmpfs here")
    try:
        (tmp_path / "tmp").mkdir()
        done = fem_rod("run", NOMINAL, "--periods", "2", "--quiet", "--json", "--out", small / "run", fresh=True,
                       env={"TMPDIR": str(tmp_path / "tmp")})
        _assert_rescued(done, tmp_path, small / "run")
    finally:
        subprocess.run(["umount", str(small)], capture_output=True)


MOCK_ENOSPC = """
import errno, sys
import fem_rod.io.results as results
from fem_rod.cli import main
real = results.write_npz
def write_npz(path, arrays):
    if str(path).startswith("{out}"):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))
    return real(path, arrays)
results.write_npz = write_npz
sys.exit(main(sys.argv[1:]))
"""


def test_mocked_enospc_at_the_write_keeps_everything_finished(tmp_path):
    out = tmp_path / "run"
    (tmp_path / "tmp").mkdir()
    done = subprocess.run([sys.executable, "-c", MOCK_ENOSPC.format(out=out), "run", NOMINAL, "--periods", "2",
                           "--quiet", "--json", "--out", str(out)], capture_output=True, text=True, cwd=REPO,
                          env={**os.environ, "TMPDIR": str(tmp_path / "tmp")}, timeout=300)
    assert "Traceback" not in done.stderr
    _assert_rescued(done, tmp_path, out)


# --- 2. one output folder, one run --------------------------------------------------------------------

def test_a_folder_of_another_run_is_refused_and_left_as_it_was(tmp_path):
    out = tmp_path / "run"
    assert fem_rod("run", NOMINAL, *QUICK, "--out", out, "--vtk").returncode == 0
    before = snapshot(out)
    done = fem_rod("run", NOMINAL, *QUICK, "--set", "alpha=1", "--out", out)
    assert done.returncode == 2
    assert_names(done.stderr, out, "nominal", "body.alpha", "0.1", "1.0", "--overwrite")   # what differs; the way out
    assert snapshot(out) == before


@pytest.mark.slow
def test_overwrite_clears_only_the_old_runs_files(tmp_path):
    out = tmp_path / "run"
    assert fem_rod("run", NOMINAL, *QUICK, "--out", out, "--vtk").returncode == 0
    (out / "my_notes.txt").write_text("keep me")
    assert len(list((out / "vtk").glob("body_*.vtp"))) == 51
    done = fem_rod("run", NOMINAL, *QUICK, "--set", "alpha=1", "--set", "numerics.output_every=5", "--out", out,
                   "--overwrite")
    assert done.returncode == 0
    assert_names(done.stderr, out)                              # the notice says which folder was cleared
    assert not (out / "vtk").exists()                           # this run wrote no VTK: none is left over
    assert (out / "my_notes.txt").read_text() == "keep me"
    scene, traj, _ = read_result(out / "result.npz")
    assert scene.body.alpha == 1.0 and traj.t.size == 11


@pytest.mark.slow
def test_the_same_run_again_replaces_its_results(tmp_path):
    out = tmp_path / "run"
    assert fem_rod("run", NOMINAL, *QUICK, "--out", out).returncode == 0
    first = read_result(out / "result.npz")[2]["metrics"]["stride"]
    done = fem_rod("run", NOMINAL, *QUICK, "--out", out)
    assert done.returncode == 0 and read_result(out / "result.npz")[2]["metrics"]["stride"] == first


def _as_foreground_job():
    """SIGINT as a terminal's foreground job has it (pytest may itself run as a background job, SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _as_background_job():
    """SIGINT ignored, as for a job started with ``&`` from a script (a batch job that gets SIGTERM)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _interrupt(args, after_steps: int = 20, signum=signal.SIGINT):
    """Start ``fem-rod ARGS --log-steps``, send ``signum`` once it has taken ``after_steps`` steps (on a
    fresh machine the first run compiles for a while first); (returncode, stderr without the per-step
    lines). A Ctrl-C reaches a foreground job; a SIGTERM is sent to a background job, whose SIGINT is ignored."""
    process = subprocess.Popen([sys.executable, "-m", "fem_rod", *map(str, args), "--log-steps"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
                               start_new_session=True,
                               preexec_fn=_as_background_job if signum == signal.SIGTERM else _as_foreground_job)
    kept, steps = [], 0
    for line in process.stderr:
        if line.startswith("t = "):
            steps += 1
            if steps >= after_steps:
                break
        else:
            kept.append(line)
    assert process.poll() is None, "the run ended before it could be interrupted: " + "".join(kept)
    process.send_signal(signum)
    _, rest = process.communicate(timeout=120)
    kept += [line for line in rest.splitlines(keepends=True) if not line.startswith("t = ")]
    return process.returncode, "".join(kept)


@pytest.mark.slow
def test_a_checkpoint_of_another_scene_is_refused_naming_its_scene(tmp_path):
    out = tmp_path / "run"
    code, err = _interrupt(["run", NOMINAL, "--quiet", "--periods", "2000", "--out", out])
    assert code == 130 and (out / "checkpoint.npz").exists()
    done = fem_rod("run", NOMINAL, *QUICK, "--set", "kappa1=0.5", "--out", out)
    assert done.returncode == 2
    assert_names(done.stderr, out, "checkpoint.npz", "nominal", "ground.kappa1", "0.0", "0.5")
    assert (out / "checkpoint.npz").exists()                    # never deleted


@pytest.mark.slow
def test_two_runs_never_write_one_folder_at_once(tmp_path):
    out = tmp_path / "run"
    first = subprocess.Popen([sys.executable, "-m", "fem_rod", "run", NOMINAL, "--quiet", "--periods", "2000",
                              "--set", "N=11", "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=REPO, start_new_session=True, preexec_fn=_as_foreground_job)
    try:
        deadline = time.time() + 60
        while not (out / ".fem-rod.lock").exists() and time.time() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        second = fem_rod("run", NOMINAL, *QUICK, "--out", out)
        assert second.returncode == 2
        assert_names(second.stderr, out)
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=120)
    assert first.returncode == 130


# --- 3. a time step must fit the forcing ---------------------------------------------------------------

@pytest.mark.parametrize("override, names", [   # the step, its steps per period, the least allowed, the fix
    ("dt=5", ["numerics.dt", "5", "0.2", "8", "0.125"]),
    ("n_w=100", ["numerics.dt", "n_w", "100", "0.5", "8", "0.00125", "N", "301"]),
])
def test_a_step_that_does_not_resolve_the_forcing_is_refused(tmp_path, override, names):
    done = fem_rod("run", NOMINAL, "--quiet", "--set", override, "--json", "--out", tmp_path / "run")
    assert done.returncode == 2 and done.stdout == ""
    assert_names(done.stderr, *names)
    assert not (tmp_path / "run").exists()


def test_thinned_output_is_allowed_with_a_note():
    done = fem_rod("run", NOMINAL, "--quiet", "--json", "--periods", "4", "--set", "N=11",
                   "--set", "numerics.output_every=50")
    data = strict_json(done.stdout)
    assert done.returncode == 0 and len(data["stride_per_period"]) == 4
    assert any("only 1 samples recorded per period" in note for note in data["notes"])


def test_the_reported_dt_is_the_step_used():
    done = fem_rod("run", NOMINAL, *QUICK, "--set", "dt=0.03", "--json")
    data = strict_json(done.stdout)
    assert done.returncode == 0 and data["n_steps"] == 33 and data["dt"] == 1.0 / 33


def test_an_si_time_step_is_refused_in_seconds(tmp_path):
    path = scene_file(tmp_path, SI_SNAKE + "[numerics]\ndt = 0.5\n")
    done = fem_rod("run", path, "--quiet", fresh=True)   # exit 2 from the installed command, too
    assert done.returncode == 2
    # the step in the file's seconds and in L/c, the forcing period in seconds, the largest step allowed
    assert_names(done.stderr, path, "numerics.dt", "0.5 s", "0.25 L/c", "n_w", "2 s", "0.25 s")


# --- 4. every file read is one guarded read ------------------------------------------------------------

GOOD_SCENE = (SCENES / "nominal.toml").read_bytes()


@pytest.mark.parametrize("case, content, names", [
    ("latin-1 comment", b"# d\xe9mo\n" + GOOD_SCENE, ["UTF-8", "0xe9"]),        # the encoding and the bad byte
    ("binary garbage", bytes(range(256)) * 4, []),
    ("utf-8 bom", b"\xef\xbb\xbf" + GOOD_SCENE, []),
    ("empty file", b"", ["[body]"]),                                            # the section a scene needs
    ("only a comment", b"# nothing here\n", ["[body]"]),
    ("numerics only", b"[numerics]\nN = 11\n", ["[body]"]),
])
def test_a_scene_file_that_cannot_be_read_is_named_with_the_reason(tmp_path, case, content, names):
    path = scene_file(tmp_path, content)
    done = fem_rod("run", path, "--quiet")
    assert done.returncode == 2
    assert_names(done.stderr, path, *names)


@pytest.mark.parametrize("target", ["directory", "/dev/zero", "missing"])
def test_a_scene_path_that_is_not_a_file(tmp_path, target):
    path = {"directory": tmp_path, "/dev/zero": Path("/dev/zero"), "missing": tmp_path / "none.toml"}[target]
    done = fem_rod("describe", path, timeout=60)
    assert done.returncode == 2 and done.stdout == ""
    assert_names(done.stderr, path)


@pytest.mark.parametrize("content, names", [
    (b"\xef\xbb\xbfscene = 'x'\n", []),
    (b"scene = 'caf\xe9.toml'\n", ["UTF-8", "0xe9"]),
    (None, []),
])
def test_a_sweep_spec_that_cannot_be_read(tmp_path, content, names):
    pytest.importorskip("xarray")
    path = tmp_path / "spec.toml"
    if content is None:
        path.mkdir()
    else:
        path.write_bytes(content)
    done = fem_rod("sweep", path, "--dry-run")
    assert done.returncode == 2
    assert_names(done.stderr, path, *names)


def _tiny_spec(tmp_path, output="sweep.nc", axes='[axes.alpha]\nvalues = [0.1, 1.0]\n') -> Path:
    spec = tmp_path / "spec.toml"
    spec.write_text(f'scene = "{NOMINAL}"\noutput = "{output}"\n[set]\nperiods = 1\nN = 11\n{axes}')
    return spec


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["cut to 100 bytes", "replaced by text", "empty", "a directory"])
def test_a_damaged_sweep_file_is_refused_and_kept(tmp_path, damage):
    pytest.importorskip("xarray")
    spec = _tiny_spec(tmp_path)
    assert fem_rod("sweep", spec, "--workers", "1", "--quiet").returncode == 0
    store = tmp_path / "sweep.nc"
    if damage == "cut to 100 bytes":
        store.write_bytes(store.read_bytes()[:100])
    elif damage == "replaced by text":
        store.write_text("these are my notes, not a sweep\n")
    elif damage == "empty":
        store.write_bytes(b"")
    else:
        store.unlink()
        store.mkdir()
    before = store.read_bytes() if store.is_file() else None
    done = fem_rod("sweep", spec, "--workers", "1", "--quiet")
    assert done.returncode == 2 and str(store) in done.stderr
    assert (store.read_bytes() if store.is_file() else None) == before


@pytest.fixture(scope="module")
def finished_result(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("finished") / "run"
    assert fem_rod("run", NOMINAL, *QUICK, "--out", out).returncode == 0
    return out / "result.npz"


@pytest.mark.parametrize("damage, names", [   # what the file lacks or holds wrongly
    ("meta only", ["t", "s"]),
    ("no fields", ["r"]),
    ("wrong shape", ["r"]),
    ("single array", []),
    ("text", []),
    ("bad stored scene", ["body.EI", "-1.0"]),
])
def test_hand_made_or_partial_result_files_are_refused_by_animate(tmp_path, finished_result, damage, names):
    scene, traj, attrs = read_result(finished_result)
    with np.load(finished_result) as archive:
        members = {name: archive[name] for name in archive.files}
    path = tmp_path / "result.npz"
    meta = json.loads(str(members["meta"]))
    if damage == "meta only":
        np.savez(path, meta=members["meta"])
    elif damage == "no fields":
        np.savez(path, meta=members["meta"], t=members["t"], s=members["s"])
    elif damage == "wrong shape":
        np.savez(path, **{**members, "field_r": members["field_r"][:, :5]})
    elif damage == "single array":
        np.save(tmp_path / "result.npy", members["t"])
        (tmp_path / "result.npy").rename(path)
    elif damage == "text":
        path.write_text("not an archive")
    else:
        meta["scene"] = "[body]\nEI = -1.0\n"
        np.savez(path, **{**members, "meta": np.array(json.dumps(meta))})
    done = fem_rod("animate", path, "--no-animation")
    assert done.returncode == 2
    assert_names(done.stderr, path, *names)
    assert not (tmp_path / "gait.png").exists()


def test_animate_warns_that_a_run_failed(tmp_path):
    out = tmp_path / "failed"
    done = fem_rod("run", NOMINAL, "--quiet", "--set", "numerics.newton_max_iter=1", "--set", "numerics.max_halvings=0",
                   "--out", out)
    assert done.returncode == 3
    drawn = fem_rod("animate", out / "result.npz", "--no-animation")
    assert drawn.returncode == 0
    assert_names(drawn.stderr, out / "result.npz", "failed")          # the warning: the file is of a failed run


# --- 5. locks and atomic writes use the real file -------------------------------------------------------

@pytest.mark.slow
def test_a_sweep_through_a_symlink_keeps_the_link_and_shares_the_lock(tmp_path):
    pytest.importorskip("xarray")
    from fem_rod.studies.sweep_store import exclusive, read_sweep

    spec = _tiny_spec(tmp_path)
    real = tmp_path / "data" / "sweep.nc"
    real.parent.mkdir()
    link = tmp_path / "link.nc"
    link.symlink_to(real)
    with exclusive(real):                            # another sweep holds the real file
        done = fem_rod("sweep", spec, "--out", link, "--workers", "1", "--quiet")
    assert done.returncode == 2
    assert_names(done.stderr, real)                            # the real file, not the link
    done = fem_rod("sweep", spec, "--out", link, "--workers", "1", "--quiet")
    assert done.returncode == 0, done.stderr
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert set(read_sweep(real).status.values.ravel()) == {"completed"}


def test_a_result_written_through_a_symlink_replaces_its_target(tmp_path):
    from fem_rod.io.files import atomic_write

    target = tmp_path / "real.txt"
    target.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    atomic_write(link, lambda tmp: tmp.write_text("new"))
    assert link.is_symlink() and target.read_text() == "new"


# --- 6. no orphans, clean interrupts ----------------------------------------------------------------------

def _descendants(pid: int) -> set[int]:
    found, todo = set(), [pid]
    while todo:
        current = todo.pop()
        for task in Path(f"/proc/{current}/task").glob("*"):
            try:
                children = (task / "children").read_text().split()
            except OSError:
                continue
            for child in map(int, children):
                if child not in found:
                    found.add(child)
                    todo.append(child)
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


@pytest.mark.slow
def test_kill_9_of_a_parallel_sweep_leaves_no_worker_or_resource_tracker(tmp_path):
    pytest.importorskip("xarray")
    spec = _tiny_spec(tmp_path, axes='[axes.alpha]\nvalues = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]\n').read_text()
    (tmp_path / "spec.toml").write_text(spec.replace("periods = 1", "periods = 400"))
    process = subprocess.Popen([sys.executable, "-m", "fem_rod", "sweep", str(tmp_path / "spec.toml"), "--workers",
                                "2", "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO,
                               start_new_session=True)
    deadline = time.time() + 60
    children: set[int] = set()
    while time.time() < deadline and len(children) < 3:       # two workers and the resource tracker
        time.sleep(0.5)
        children = _descendants(process.pid)
    assert len(children) >= 3, f"the sweep started only {children}"
    process.kill()
    process.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(_alive(pid) for pid in children):
        time.sleep(0.2)
    left = [pid for pid in children if _alive(pid)]
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    assert not left, f"processes left behind after kill -9 of the sweep: {left}"


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_on_run_saves_where_it_stopped_and_the_rerun_resumes(tmp_path, signum):
    out = tmp_path / "run"
    # 5000 steps: the log's pipe (about 650 lines) holds the run back until the test has read 20 of them
    args = ["run", NOMINAL, "--quiet", "--periods", "100", "--set", "N=11", "--out", out]
    code, err = _interrupt(args, signum=signum)
    assert code == 130 and err.count("\n") == 1
    assert_names(err, out / "checkpoint.npz")
    assert not (out / "result.npz").exists()
    with np.load(out / "checkpoint.npz") as archive:
        stopped = float(archive["traj/t"][-1])
    assert 0 < stopped < 100
    resumed = fem_rod(*args, "--json")
    assert resumed.returncode == 0 and not (out / "checkpoint.npz").exists()
    whole = fem_rod(*args[:-2], "--json")
    assert strict_json(resumed.stdout)["stride"] == strict_json(whole.stdout)["stride"]


@pytest.mark.slow
def test_ctrl_c_without_out_says_nothing_was_saved():
    code, err = _interrupt(["run", NOMINAL, "--quiet", "--periods", "2000", "--set", "N=11"])
    assert code == 130 and err.count("\n") == 1
    assert_names(err, "--out")                                  # what would have saved it


# --- 7. every option is validated -------------------------------------------------------------------------

@pytest.mark.parametrize("argv, names", [   # the option or field, and the value given
    (["run", NOMINAL, "--vtk-every", "0", "--vtk"], ["--vtk-every", "0"]),
    (["run", NOMINAL, "--vtk-every", "-3", "--vtk"], ["--vtk-every", "-3"]),
    (["run", NOMINAL, "--checkpoint-every", "0"], ["--checkpoint-every", "0"]),
    (["run", NOMINAL, "--checkpoint-every", "nan"], ["--checkpoint-every", "nan"]),
    (["run", NOMINAL, "--checkpoint-every", "-1"], ["--checkpoint-every", "-1"]),
    (["run", NOMINAL, "--periods", "inf"], ["--periods", "inf"]),
    (["run", NOMINAL, "--set", "alpha=1", "--set", "body.alpha=2"], ["alpha=1", "body.alpha=2", "body.alpha"]),
    (["run", NOMINAL, "--periods", "3", "--set", "periods=5"], ["run.periods", "periods=5"]),
    (["run", NOMINAL, "--set", "N=2", "--set", "actuation=none"], ["numerics.N", "2", "box", "3"]),
    (["run", NOMINAL, "--solver", "fem", "--set", "N=2", "--set", "actuation=none"], ["numerics.N", "2", "fem", "3"]),
    (["run", NOMINAL, "--set", "N=3"], ["numerics.N", "3", "actuation"]),
    (["run", NOMINAL, "--set", "dt=1e-9"], ["numerics.output_every", "2e+10"]),        # the samples it would record
    (["run", NOMINAL, "--set", "numerics.N=1e3"], ["numerics.N", "1000.0"]),
    (["run", NOMINAL, "--set", "ground.kapa1=none"], ["kapa1", "[ground]", "'kappa1'"]),   # 'kappa1': the suggestion
    (["sweep", "spec.toml", "--scheduler", "notaurl"], ["--scheduler", "notaurl"]),
    (["sweep", "spec.toml", "--save-interval", "nan"], ["--save-interval", "nan"]),
    (["sweep", "spec.toml", "--workers", "0"], ["--workers", "0"]),
    (["convergence", NOMINAL, "--head-time", "50", "--periods", "2"], ["--head-time", "50"]),
    (["convergence", NOMINAL, "--steps-per-period", "2,4,8"], ["--steps-per-period", "2", "numerics.dt", "0.5"]),
    (["convergence", NOMINAL, "--nodes", "2,4,8"], ["--nodes", "2"]),
    (["convergence", NOMINAL, "--schemes", "rk4"], ["--schemes", "rk4"]),
])
def test_bad_options_exit_2_before_anything_runs(tmp_path, argv, names):
    done = fem_rod(*argv, "--out", tmp_path / "out", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert_names(done.stderr, *names)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv, names", [
    (["--frames", "0"], ["--frames", "0"]),
    (["--frames", "-5"], ["--frames", "-5"]),
    (["--fps", "0"], ["--fps", "0"]),
    (["--out", "movie.txt"], ["--out", ".gif", ".mp4"]),          # the suffixes allowed
    (["--out", "/dev/null/movie.gif"], ["--out", "/dev/null/movie.gif"]),
    (["--out", "movie.GIF"], ["--out", ".gif", ".mp4"]),
    (["--out", ""], ["--out"]),
])
def test_bad_animate_options_write_nothing(tmp_path, finished_result, argv, names):
    before = snapshot(finished_result.parent)
    done = fem_rod("animate", finished_result, *argv, cwd=tmp_path)
    assert done.returncode == 2
    assert_names(done.stderr, *names)
    assert snapshot(finished_result.parent) == before and not list(tmp_path.iterdir())


def test_an_empty_or_overlong_out_is_refused(tmp_path):
    empty = fem_rod("run", NOMINAL, *QUICK, "--out", "", cwd=tmp_path)
    assert empty.returncode == 2 and not list(tmp_path.iterdir())
    assert_names(empty.stderr, "--out")
    long = fem_rod("run", NOMINAL, *QUICK, "--out", tmp_path / ("x" * 300), cwd=tmp_path)
    assert long.returncode == 2 and not list(tmp_path.iterdir())
    assert_names(long.stderr, "--out", "255")                    # the file system's limit on a name


@pytest.mark.slow
def test_animate_into_a_new_folder_writes_the_file_it_reports(tmp_path, finished_result):
    movie = tmp_path / "new" / "folder" / "body.gif"
    done = fem_rod("animate", finished_result, "--out", movie, "--frames", "3", fresh=True)
    assert done.returncode == 0 and f"animation: {movie}" in done.stdout and movie.stat().st_size > 0


# --- 8. output that parses, messages in the user's units ----------------------------------------------------

SI_SNAKE = """units = "SI"
name = "si_snake"
[body]
length = 1.0
mass_per_length = 0.5
EI = 0.8
alpha = 0.02
[ground]
mu_n = 0.2
mu_t = 0.1
[actuation]
amplitude = 2.0
wave_speed = 0.5
"""


@pytest.mark.slow
def test_every_json_output_is_strict_json(tmp_path):
    """run --json (a steady run with Q = 0 has an undefined periodicity residual), result.npz meta and
    convergence.json all parse with a parser that refuses NaN."""
    steady = fem_rod("run", NOMINAL, "--quiet", "--json", "--protocol", "steady", "--set", "Q=0", "--set", "N=11",
                     "--periods", "2")
    assert steady.returncode in (0, 3)
    data = strict_json(steady.stdout)
    assert data["protocol"] == "steady" and data["efficiency"] is None
    out = tmp_path / "run"
    assert fem_rod("run", NOMINAL, *QUICK, "--set", "Q=0", "--json", "--out", out).returncode == 0
    with np.load(out / "result.npz") as archive:
        strict_json(str(archive["meta"]))
    study = fem_rod("convergence", NOMINAL, "--solver", "box", "--schemes", "bdf2", "--periods", "1", "--nodes",
                    "11,13,15", "--steps-per-period", "10,12,14", "--out", tmp_path / "study", "--quiet")
    assert study.returncode == 0
    rows = strict_json((tmp_path / "study" / "convergence.json").read_text())
    assert rows and all("order" in row for row in rows)


@pytest.mark.slow
def test_a_damaged_convergence_run_file_is_reported_and_run_again(tmp_path):
    """The convergence study's per-level cache goes through the guarded read: a truncated, binary or
    foreign file is named on stderr and that level alone is computed again, to the same table."""
    args = ["convergence", NOMINAL, "--solver", "box", "--schemes", "bdf2", "--periods", "1", "--nodes", "11,13,15",
            "--steps-per-period", "10,12,14", "--quiet", "--out", tmp_path / "study"]
    assert fem_rod(*args).returncode == 0
    clean = strict_json((tmp_path / "study" / "convergence.json").read_text())
    runs = sorted((tmp_path / "study" / "runs").glob("*.json"))
    damaged = {runs[0]: runs[0].read_text()[:20], runs[1]: "\x00\x01binary", runs[2]: '{"not": "a level"}'}
    for path, text in damaged.items():
        path.write_text(text)
    again = fem_rod(*args)
    assert again.returncode == 0 and "Traceback" not in again.stderr
    for path in damaged:
        assert strict_json(path.read_text()) != {"not": "a level"}
    assert_names(again.stderr, *damaged)
    assert sum(any(str(path) in line for path in damaged) for line in again.stderr.splitlines()) == 3
    def without_wall_times(rows):
        return [{key: value for key, value in row.items() if key != "wall_time_s"} for row in rows]
    assert without_wall_times(strict_json((tmp_path / "study" / "convergence.json").read_text())) == \
        without_wall_times(clean)


@pytest.mark.slow
def test_no_travel_direction_below_the_noise_floor():
    still = strict_json(fem_rod("run", NOMINAL, "--quiet", "--json", "--periods", "4", "--set", "kappa2=0").stdout)
    assert abs(still["stride"]) < still["stride_noise_floor"] and still["travel_direction"] is None
    assert any("noise floor" in note for note in still["notes"])
    moving = strict_json(fem_rod("run", NOMINAL, "--quiet", "--json", "--periods", "4").stdout)
    assert abs(moving["stride"]) > 10 * moving["stride_noise_floor"] and moving["travel_direction"][0] < -0.99


def test_an_si_scene_reports_si_values(tmp_path):
    path = scene_file(tmp_path, SI_SNAKE + "[numerics]\nN = 21\ndt = 0.04\n[run]\nperiods = 2\n")
    done = fem_rod("run", path, "--quiet", "--json", "--out", tmp_path / "run")
    assert done.returncode == 0, done.stderr
    data = strict_json(done.stdout)
    si = data["si"]
    assert si["period_s"] == pytest.approx(2.0) and si["dt_s"] == pytest.approx(0.04)     # L/c = 2 s
    assert si["stride_m"] == pytest.approx(data["stride"] * 1.0)
    assert si["speed_m_per_s"] == pytest.approx(data["speed"] * 0.5) and si["efficiency"] == data["efficiency"]
    header = (tmp_path / "run" / "periods.csv").read_text().splitlines()[0].split(",")
    assert "stride" in header and "stride_m" in header and "t_end_s" in header
    assert read_result(tmp_path / "run" / "result.npz")[2]["si"]["time_s"] == pytest.approx(2.0)
    text = fem_rod("run", path, "--quiet").stdout
    assert "dt = 0.04 s = 0.02 L/c" in text and "in SI" in text and " m per period of 2 s" in text


@pytest.mark.parametrize("section, names", [   # the field, the value given and the bound, in the file's units
    ("[numerics]\ndt = 100.0\n", ["numerics.dt", "100.0 s", "20 s"]),
    ("", ["body.EI", "1000000000000.0 N m^2", "1.25e+08 N m^2"]),
])
def test_si_validation_quotes_the_users_value_and_unit(tmp_path, section, names):
    text = SI_SNAKE if section else SI_SNAKE.replace("EI = 0.8", "EI = 1e12")
    done = fem_rod("describe", scene_file(tmp_path, text + section))
    assert done.returncode == 2
    assert_names(done.stderr, *names)


def test_describe_an_si_scene_shows_seconds_and_the_set_rule(tmp_path):
    done = fem_rod("describe", scene_file(tmp_path, SI_SNAKE + "[numerics]\ndt = 0.02\n"))
    assert done.returncode == 0
    assert "dt = 0.02 s = 0.01 L/c (T/100)" in done.stdout and "mu_t" in done.stdout
    assert "short names is always in these units" in done.stdout and "numerics.dt, is in these units" in done.stdout


def test_unset_switches_to_directional_friction_from_the_command_line():
    done = fem_rod("describe", NOMINAL, "--set", "ground.kappa1=none", "--set", "ground.kappa1_forward=0.2",
                   "--set", "ground.kappa1_backward=0.6")
    assert done.returncode == 0 and "kappa1_forward" in done.stdout and "mu_f" in done.stdout
    assert "mu_b" in done.stdout and "mu_t" not in done.stdout
    refused = fem_rod("describe", NOMINAL, "--set", "ground.kappa1_forward=0.2", "--set", "ground.kappa1_backward=0.6")
    assert refused.returncode == 2
    assert_names(refused.stderr, "kappa1", "kappa1_forward", "kappa1_backward")


def test_an_internal_error_is_one_line_unless_debug(tmp_path):
    crash = ("import sys, fem_rod.cli.describe as run\n"
             "def broken(args):\n    raise RuntimeError('boom')\n"
             "run.describe = broken\nfrom fem_rod.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    quiet = subprocess.run([sys.executable, "-c", crash, "describe", NOMINAL], capture_output=True, text=True, cwd=REPO)
    assert quiet.returncode == 1 and "Traceback" not in quiet.stderr and quiet.stderr.count("\n") == 1
    assert_names(quiet.stderr, "RuntimeError", "boom", "--debug")      # what went wrong, and how to see where
    loud = subprocess.run([sys.executable, "-c", crash, "--debug", "describe", NOMINAL], capture_output=True,
                          text=True, cwd=REPO)
    assert loud.returncode == 1 and "Traceback" in loud.stderr


def test_a_closed_stdout_is_not_a_traceback():
    done = subprocess.run(f"{sys.executable} -m fem_rod describe {NOMINAL} | head -1", shell=True, capture_output=True,
                          text=True, cwd=REPO)
    assert "Traceback" not in done.stderr and done.stdout.startswith("scene 'nominal'")


# --- 9. scale of validation ---------------------------------------------------------------------------------

# Peak memory of this process alone: VmHWM of its own address space. (ru_maxrss would keep the peak of
# the forking parent across exec: a pytest worker holding the FEM forms made it read 1.06 GB.)
MEASURE = ("import sys, time\nfrom fem_rod.cli import main\nstart = time.perf_counter()\n"
           "code = main(sys.argv[1:])\n"
           "peak = next(line.split()[1] for line in open('/proc/self/status') if line.startswith('VmHWM:'))\n"
           "print(code, time.perf_counter() - start, peak)\n")


def test_dry_run_of_a_million_point_spec_answers_in_seconds_in_bounded_memory(tmp_path):
    pytest.importorskip("xarray")
    spec = _tiny_spec(tmp_path, axes="[axes.alpha]\nstart = 0.01\nstop = 100.0\nnum = 1000000\n")
    done = subprocess.run([sys.executable, "-c", MEASURE, "sweep", str(spec), "--dry-run"], capture_output=True,
                          text=True, cwd=REPO, timeout=120)
    code, seconds, max_rss_kb = done.stdout.split()
    assert int(code) == 0 and "1000000 points" in done.stderr and "validated: the ends and 1000 values" in done.stderr
    assert float(seconds) < 30 and int(max_rss_kb) < 1_000_000      # measured 3.9 s and 218 MB


def test_an_axis_that_repeats_a_value_is_refused(tmp_path):
    pytest.importorskip("xarray")
    spec = _tiny_spec(tmp_path, axes="[axes.alpha]\nstart = 1.0\nstop = 1.0\nnum = 3\n")
    done = fem_rod("sweep", spec, "--dry-run")
    assert done.returncode == 2
    assert_names(done.stderr, spec, "axes.alpha", "num", "1")


def test_a_grid_point_invalid_only_in_combination_is_recorded_not_run(tmp_path, monkeypatch):
    """Above the eager limit only some points are checked up front; the others are built lazily, and one that
    two axes make invalid together (dt = 0.1 is T/10 at n_w = 1 but T/5 at n_w = 2) becomes an error."""
    pytest.importorskip("xarray")
    from fem_rod.studies import sweep_spec
    from fem_rod.studies.sweep import run_sweep
    from fem_rod.studies.sweep_store import read_sweep

    monkeypatch.setattr(sweep_spec, "CHECK_EVERY_POINT", 0)
    spec = sweep_spec.sweep_spec_from_dict({"scene": NOMINAL, "output": "grid.nc", "set": {"periods": 1, "N": 11},
                                            "axes": {"dt": {"values": [0.02, 0.1, 0.01]},
                                                     "n_w": {"values": [1.0, 2.0, 0.5]}}}, tmp_path)
    assert "2 of the 9 points" in spec.checked or "of the 9 points" in spec.checked
    report = run_sweep(spec, workers=1, progress=False)
    status = read_sweep(report.output).status.values
    assert status[1, 1] == "error" and (status != "error").sum() == 8
    message = read_sweep(report.output).message.values[1, 1]
    assert_names(message, "numerics.dt", "0.1", "n_w", "2")
