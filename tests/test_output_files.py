"""`-o` through the real `pcgc` CLI (subprocesses): where output goes, what it keeps, what it leaves.

The suite runs as root here. Root ignores permission bits (CAP_DAC_OVERRIDE), so the cases about
an unwritable folder or a read-only file run pcgc under `setpriv` with that capability dropped:
the same uid 0, subject to the mode bits like any user. A read-only file system is a read-only
bind mount and a full disk a 64 KiB tmpfs, each inside a private mount namespace (`unshare -m`)
that only that one command sees. Those cases are skipped where the tools are not allowed.
"""

from __future__ import annotations

import os
import pathlib
import resource
import shutil
import signal
import stat
import struct
import subprocess
import sys
import tempfile
import threading
import time
import zipfile

import pytest
from conftest import ROOT, default_signals

from proc3d.output import STALE_AFTER

TABLE = ROOT / "examples" / "table.pcg"
HIERARCHY = ROOT / "tests" / "data" / "structurenet" / "example_boxshape.json"
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
PCGC = [sys.executable, "-m", "proc3d.cli"]


def pcgc(*args, prefix=(), **kw):
    """Run pcgc; `prefix` runs it under another command (setpriv)."""
    kw.setdefault("env", ENV)
    kw.setdefault("cwd", ROOT)  # `python -m` puts the working folder first on sys.path
    return subprocess.run([*prefix, *PCGC, *args], capture_output=True, timeout=300, **kw)


def temporaries(*folders: pathlib.Path) -> list[str]:
    return [p.name for f in folders for p in f.iterdir() if p.name.startswith(".pcgc-")]


def refused(r: subprocess.CompletedProcess[bytes], code: str) -> str:
    err = r.stderr.decode()
    assert r.returncode == 1, err
    assert f"error[{code}]" in err and "= help:" in err and "Traceback" not in err, err
    return err


@pytest.fixture(scope="module")
def table_stl(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    out = tmp_path_factory.mktemp("ref") / "table.stl"
    assert pcgc(str(TABLE), "--target", "stl", "-o", str(out)).returncode == 0
    return out.read_bytes()


# ── where the output goes ─────────────────────────────────────────────────────────────────────


@pytest.mark.parametrize("dash", ["-", "/dev/stdout"])
def test_dash_and_dev_stdout_are_standard_output(tmp_path, table_stl, dash):
    r = pcgc(str(TABLE), "--target", "stl", "-o", dash, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == table_stl  # binary, whole
    assert list(tmp_path.iterdir()) == []  # no file named "-"


@pytest.mark.parametrize(
    "args",
    [["grammar", "--format", "lark"], ["dataset", str(TABLE)], ["extract", str(HIERARCHY)]],
    ids=["grammar", "dataset", "extract"],
)
def test_other_commands_write_standard_output_too(tmp_path, args):
    r = pcgc(*args, "-o", "-", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert len(r.stdout) > 100 and list(tmp_path.iterdir()) == []


def test_a_fifo_is_written_not_replaced(tmp_path, table_stl):
    fifo = tmp_path / "pipe.stl"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    r = pcgc(str(TABLE), "--target", "stl", "-o", str(fifo))
    reader.join(timeout=60)
    assert r.returncode == 0, r.stderr
    assert got == [table_stl]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert temporaries(tmp_path) == []


def test_a_character_device_is_written_not_replaced(tmp_path):
    # A twin of /dev/null (char 1:3) in our own folder: the real one is shared by the machine.
    null = tmp_path / "null"
    try:
        os.mknod(null, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except PermissionError:
        pytest.skip("mknod is not allowed here")
    before = os.lstat(null)
    r = pcgc(str(TABLE), "--target", "stl", "-o", str(null))
    assert r.returncode == 0, r.stderr
    after = os.lstat(null)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev and after.st_ino == before.st_ino
    assert temporaries(tmp_path) == []


def test_a_full_character_device_is_a_diagnostic():
    err = refused(pcgc(str(TABLE), "--target", "stl", "-o", "/dev/full"), "PCG073")
    assert "no space left" in err


def test_a_symlink_writes_its_target_and_stays(tmp_path, table_stl):
    # The link sits in a folder pcgc may not write (so the temporary file must go beside the
    # target); root would write it anyway, hence setpriv (see the module docstring).
    links, models = tmp_path / "links", tmp_path / "models"
    links.mkdir()
    models.mkdir()
    target = models / "table.stl"
    target.write_bytes(b"old")
    target.chmod(0o640)
    (links / "table.stl").symlink_to(target)
    links.chmod(0o555)
    try:
        r = pcgc(str(TABLE), "--target", "stl", "-o", str(links / "table.stl"), **_unprivileged())
    finally:
        links.chmod(0o755)
    assert r.returncode == 0, r.stderr
    assert os.readlink(links / "table.stl") == str(target)
    assert target.read_bytes() == table_stl
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
    assert temporaries(links, models) == []


def test_a_dangling_symlink_creates_its_target(tmp_path):
    (tmp_path / "link.ir").symlink_to("made.ir")
    assert pcgc(str(TABLE), "--target", "ir", "-o", str(tmp_path / "link.ir")).returncode == 0
    assert (tmp_path / "link.ir").is_symlink() and (tmp_path / "made.ir").read_text().startswith("pcg-ir")


def test_fmt_in_place_keeps_mode_and_link(tmp_path):
    real = tmp_path / "real.pcg"
    real.write_text("out   cube( size = 2 )\n")
    real.chmod(0o600)
    (tmp_path / "link.pcg").symlink_to(real)
    r = pcgc("fmt", str(tmp_path / "link.pcg"))
    assert r.returncode == 0, r.stderr
    assert real.read_text() == "out cube(size=2)\n"
    assert (tmp_path / "link.pcg").is_symlink() and stat.S_IMODE(real.stat().st_mode) == 0o600
    assert temporaries(tmp_path) == []


def test_output_onto_the_input_file(tmp_path):
    src = tmp_path / "t.pcg"
    src.write_text("out cube()\n")
    assert pcgc(str(src), "--target", "ir", "-o", str(src)).returncode == 0
    assert src.read_text().startswith("pcg-ir 1")


# ── modes ─────────────────────────────────────────────────────────────────────────────────────


def test_an_existing_file_keeps_its_mode(tmp_path):
    out = tmp_path / "secret.ir"
    out.write_text("old")
    out.chmod(0o600)
    assert pcgc(str(TABLE), "--target", "ir", "-o", str(out)).returncode == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o600 and out.read_text().startswith("pcg-ir")


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o027, 0o640), (0o077, 0o600)])
def test_a_new_file_gets_0666_less_the_umask(tmp_path, umask, mode):
    for target, name in (("ir", "t.ir"), ("usd", "t.usdc")):  # a file we write, and one usd-core writes
        r = pcgc(str(TABLE), "--target", target, "-o", str(tmp_path / name), preexec_fn=lambda: os.umask(umask))
        assert r.returncode == 0, r.stderr
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == mode, name


# ── path errors: diagnostics, the old file intact ─────────────────────────────────────────────


def test_a_missing_folder(tmp_path):
    err = refused(pcgc(str(TABLE), "--target", "stl", "-o", str(tmp_path / "no" / "t.stl")), "PCG070")
    assert "does not exist" in err and "mkdir -p" in err
    assert list(tmp_path.iterdir()) == []


def test_a_path_through_a_file(tmp_path):
    (tmp_path / "file").write_text("x")
    err = refused(pcgc(str(TABLE), "--target", "ir", "-o", str(tmp_path / "file" / "t.ir")), "PCG070")
    assert "is a file, not a folder" in err and (tmp_path / "file").read_text() == "x"


@pytest.mark.parametrize("trailing", ["", "/"])
def test_a_folder_as_output(tmp_path, trailing):
    (tmp_path / "models").mkdir()
    refused(pcgc(str(TABLE), "--target", "ir", "-o", str(tmp_path / "models") + trailing), "PCG071")
    assert list((tmp_path / "models").iterdir()) == []


def test_a_name_too_long(tmp_path):
    err = refused(pcgc(str(TABLE), "--target", "ir", "-o", str(tmp_path / ("a" * 300 + ".ir"))), "PCG074")
    assert "too long" in err and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [["extract", str(HIERARCHY)], ["dataset", str(TABLE)]], ids=["extract", "dataset"])
def test_commands_that_create_their_folders(tmp_path, args):
    # extract and dataset make the folders of their output (a batch writes a tree), but a file in
    # the way is still a diagnostic, not a traceback.
    assert pcgc(*args, "-o", str(tmp_path / "new" / "deeper" / "out.txt")).returncode == 0
    assert (tmp_path / "new" / "deeper" / "out.txt").stat().st_size > 0
    (tmp_path / "file").write_text("x")
    err = refused(pcgc(*args, "-o", str(tmp_path / "file" / "out.txt")), "PCG070")
    assert "is a file, not a folder" in err and (tmp_path / "file").read_text() == "x"


def test_a_folder_this_user_may_not_write(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    try:
        r = pcgc(str(TABLE), "--target", "ir", "-o", str(locked / "t.ir"), **_unprivileged())
    finally:
        locked.chmod(0o755)
    assert "permission denied" in refused(r, "PCG072")
    assert list(locked.iterdir()) == []


def test_a_read_only_file(tmp_path):
    out = tmp_path / "t.ir"
    out.write_text("old")
    out.chmod(0o444)
    # As root, like a shell's `>`, pcgc writes it anyway: the mode bits do not bind root.
    # Without CAP_DAC_OVERRIDE (any other user) it is refused, although a rename could replace it.
    err = refused(pcgc(str(TABLE), "--target", "ir", "-o", str(out), **_unprivileged()), "PCG072")
    assert "read-only" in err and out.read_text() == "old" and temporaries(tmp_path) == []
    assert pcgc(str(TABLE), "--target", "ir", "-o", str(out)).returncode == 0
    assert out.read_text().startswith("pcg-ir") and stat.S_IMODE(out.stat().st_mode) == 0o444


def test_a_read_only_file_system(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    (ro / "t.ir").write_text("old")
    r = _in_mount_namespace(f"mount --bind -o ro {ro} {ro} && mount -o remount,bind,ro {ro}", ro / "t.ir")
    err = refused(r, "PCG072")
    assert "read-only" in err and (ro / "t.ir").read_text() == "old" and temporaries(ro) == []


@pytest.mark.parametrize("name", ["t.stl", "t.usdc", "t.usdz"])  # our own write, and usd-core's
def test_a_full_disk_keeps_the_old_file(tmp_path, name):
    small, grid = tmp_path / "small", tmp_path / "grid.pcg"
    small.mkdir()
    grid.write_text("out grid(vertices_x=200, vertices_y=200)\n")  # 1 MB or more in every format
    out = small / name
    target = "stl" if name.endswith("stl") else "usd"
    setup = f"mount -t tmpfs -o size=16k tmpfs {small} && echo old > {out}"
    r = _in_mount_namespace(setup, out, target, program=grid, after=f"cat {out}; ls -a {small}")
    err = refused(r, "PCG073")
    assert "no space left" in err
    assert r.stdout.decode().split() == ["old", ".", "..", name]  # as the namespace saw it after


def test_a_file_size_limit_fails_cleanly(tmp_path):
    # RLIMIT_FSIZE (with SIGXFSZ ignored, as a shell's `ulimit -f` leaves a write to fail with EFBIG):
    # the write of the temporary file fails part way; the old file stays and the temporary goes.
    out = tmp_path / "t.stl"
    out.write_bytes(b"old")

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    err = refused(pcgc(str(TABLE), "--target", "stl", "-o", str(out), preexec_fn=limit), "PCG073")
    assert "limit" in err and out.read_bytes() == b"old" and temporaries(tmp_path) == []


def test_a_failed_compile_leaves_the_old_file(tmp_path):
    out, bad = tmp_path / "t.ir", tmp_path / "bad.pcg"
    out.write_text("old")
    bad.write_text("out cube(\n")
    refused(pcgc(str(bad), "--target", "ir", "-o", str(out)), "PCG001")
    assert out.read_text() == "old" and temporaries(tmp_path) == []


def test_a_tool_that_cannot_start_leaves_the_old_file(tmp_path):
    out = tmp_path / "t.png"
    out.write_bytes(b"old")
    env = {**ENV, "PROC3D_BLENDER_PYTHON": str(tmp_path / "no-such-python")}
    err = refused(pcgc("render", str(TABLE), "-o", str(out), env=env), "PCG310")
    assert "no-such-python" in err and out.read_bytes() == b"old" and temporaries(tmp_path) == []


# ── signals and temporary files ───────────────────────────────────────────────────────────────


def test_sigterm_and_sigint_during_a_write_leave_nothing(tmp_path):
    # `pcgc render` keeps its temporary PNG open for as long as Blender runs: here a "Blender" that
    # only waits (PROC3D_BLENDER_PYTHON names it), so the signal surely lands mid-write.
    for signum, status in ((signal.SIGTERM, -signal.SIGTERM), (signal.SIGINT, 130)):
        out = tmp_path / "t.png"
        out.write_bytes(b"old")
        proc, seen = _render_waiting(tmp_path, out)
        proc.send_signal(signum)
        proc.wait(timeout=60)
        assert proc.returncode == status, signum
        assert out.read_bytes() == b"old"
        assert temporaries(tmp_path) == [] and seen not in os.listdir(tmp_path)
        assert not _scratch_of(proc.pid)  # the job file in the temporary folder went too
        assert proc.stderr is not None and b"Traceback" not in proc.stderr.read()


def test_sigterm_during_a_usd_conversion(tmp_path):
    # The conversion that left a 95 MB .usda behind: parsed from memory now, the crate beside the
    # output. The process is stopped the moment its temporary file exists, then sent SIGTERM.
    big = tmp_path / "big.pcg"
    big.write_text("out grid(vertices_x=490, vertices_y=500)\n")  # just under the 250,000 budget
    out = tmp_path / "big.usdz"
    for _attempt in range(3):
        proc = subprocess.Popen(
            [*PCGC, str(big), "--target", "usd", "-o", str(out)],
            env=ENV,
            cwd=ROOT,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=default_signals,
        )
        caught = _stop_while(proc, lambda: temporaries(tmp_path))
        proc.send_signal(signal.SIGTERM)
        proc.send_signal(signal.SIGCONT)
        proc.wait(timeout=120)
        assert proc.stderr is not None and "Traceback" not in proc.stderr.read()
        if caught:
            break
        out.unlink(missing_ok=True)  # it finished before we saw it: try again
    assert caught, "never caught the write in progress"
    assert proc.returncode == -signal.SIGTERM
    assert not out.exists() and temporaries(tmp_path) == []


def test_kill_9_leftovers_are_removed_by_a_later_run(tmp_path):
    out = tmp_path / "t.png"
    proc, seen = _render_waiting(tmp_path, out, session=True)
    os.killpg(proc.pid, signal.SIGKILL)  # pcgc and its "Blender"
    proc.wait(timeout=60)
    assert temporaries(tmp_path) == [seen]  # SIGKILL: no chance to clean up
    for name in _scratch_of(proc.pid):  # its job file in the temporary folder: the same rule, our mess
        os.unlink(os.path.join(tempfile.gettempdir(), name))
    leftover = tmp_path / seen
    old = time.time() - STALE_AFTER - 60
    os.utime(leftover, (old, old))
    fresh_dead = tmp_path / f".pcgc-{proc.pid}-0123abcd.tmp.ir"  # dead, but recent: kept
    fresh_dead.write_text("")
    old_live = tmp_path / f".pcgc-{os.getpid()}-4567cdef.tmp.ir"  # old, but its process is alive: kept
    old_live.write_text("")
    os.utime(old_live, (old, old))
    tool_own = tmp_path / f".pcgc-{proc.pid}-89abcdef.tmp.QxY12z"  # a tool's temporary under our name
    tool_own.write_text("")
    os.utime(tool_own, (old, old))
    unrelated = tmp_path / ".pcgc-notes.txt"
    unrelated.write_text("mine")
    os.utime(unrelated, (old, old))
    assert pcgc(str(TABLE), "--target", "ir", "-o", str(tmp_path / "t.ir")).returncode == 0
    assert sorted(temporaries(tmp_path)) == sorted([fresh_dead.name, old_live.name, unrelated.name])
    for p in (fresh_dead, old_live, unrelated):
        p.unlink()


# ── deterministic USD binaries ────────────────────────────────────────────────────────────────


def test_usdz_and_usdc_are_byte_identical_between_runs(tmp_path):
    # The zip entry's time comes from the crate file's mtime in local time: two runs more than the
    # zip format's 2-second resolution apart, in time zones 5.5 hours apart (POSIX TZ strings need
    # no tz database), must still give the same bytes.
    outs = {}
    for run, tz in enumerate(("UTC0", "IST-5:30")):
        if run:
            time.sleep(2.1)
        for ext in ("usdz", "usdc"):
            out = tmp_path / f"{run}.{ext}"
            assert pcgc(str(TABLE), "--target", "usd", "-o", str(out), env={**ENV, "TZ": tz}).returncode == 0
            outs[run, ext] = out.read_bytes()
    assert outs[0, "usdz"] == outs[1, "usdz"] and outs[0, "usdc"] == outs[1, "usdc"]
    (entry,) = zipfile.ZipFile(tmp_path / "0.usdz").infolist()
    assert entry.filename == "table.usdc" and entry.date_time == (1980, 1, 1, 0, 0, 0)
    raw = outs[0, "usdz"]
    name_len, extra_len = struct.unpack_from("<HH", raw, entry.header_offset + 26)
    assert entry.compress_type == zipfile.ZIP_STORED  # the usdz rules: stored, data 64-byte aligned
    assert (entry.header_offset + 30 + name_len + extra_len) % 64 == 0
    with zipfile.ZipFile(tmp_path / "0.usdz") as z:
        assert z.read("table.usdc") == outs[0, "usdc"]  # the package holds exactly the .usdc
    assert temporaries(tmp_path) == []


# ── helpers ───────────────────────────────────────────────────────────────────────────────────


def _unprivileged() -> dict[str, object]:
    """Run as root without CAP_DAC_OVERRIDE: permission bits apply again."""
    if shutil.which("setpriv") is None:
        pytest.skip("setpriv is not installed")
    probe = subprocess.run(["setpriv", "--bounding-set=-dac_override,-dac_read_search", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("setpriv cannot drop capabilities here")
    return {"prefix": ["setpriv", "--bounding-set=-dac_override,-dac_read_search"]}


def _in_mount_namespace(setup, out, target="ir", program=TABLE, after=""):
    """`setup` (mounts), pcgc, then `after`, in a mount namespace of their own: nobody else sees
    the mounts, and they vanish with it."""
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode:
        pytest.skip("no private mount namespaces here")
    command = " ".join(f"'{a}'" for a in [*PCGC, str(program), "--target", target, "-o", str(out)])
    script = f"{setup} || exit 99; {command}; status=$?; {after or 'true'}; exit $status"
    r = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, env=ENV, cwd=ROOT, timeout=300)
    if r.returncode == 99:
        pytest.skip(f"cannot mount here: {r.stderr.decode().strip()}")
    return r


def _render_waiting(folder, out, session=False):
    """`pcgc render` with a "Blender" that waits: returns once that child runs, with the name of
    pcgc's temporary file (which exists from before the child starts until it ends)."""
    blender = folder / "waiting-blender.sh"
    blender.write_text("#!/bin/sh\nexec sleep 120\n")
    blender.chmod(0o755)
    env = {**ENV, "PROC3D_BLENDER_PYTHON": str(blender)}
    proc = subprocess.Popen(
        [*PCGC, "render", str(TABLE), "-o", str(out)],
        env=env,
        cwd=ROOT,
        stderr=subprocess.PIPE,
        start_new_session=session,
        preexec_fn=default_signals,
    )
    deadline = time.monotonic() + 60
    while not (temporaries(folder) and _children(proc.pid)):
        assert proc.poll() is None and time.monotonic() < deadline, "Blender never started"
        time.sleep(0.01)
    (seen,) = temporaries(folder)
    return proc, seen


def _children(pid):
    try:
        return pathlib.Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return []


def _stop_while(proc, busy):
    """SIGSTOP `proc` as soon as `busy()` is true; True if it still is once stopped."""
    while proc.poll() is None:
        if busy():
            proc.send_signal(signal.SIGSTOP)
            if busy():
                return True
            proc.send_signal(signal.SIGCONT)
        time.sleep(0.002)
    return False


def _scratch_of(pid):
    return [n for n in os.listdir(tempfile.gettempdir()) if n.startswith(f".pcgc-{pid}-")]
