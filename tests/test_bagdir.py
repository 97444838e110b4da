"""`--overwrite` can never destroy (issue 10 item 4): it replaces only a directory that is an hmr bag
(nothing in it but what a run writes) and that no live run holds (the run's lock in the bag
directory); anything else is refused with exit 2 before any process starts, and left as it was.
No DDS: every refused run stops before the launcher."""

import os
import signal
import subprocess
import sys

import pytest
from conftest import HMR, REPO, SCENARIOS

from hmr.bagdir import RUN_LOCK, BagDirError, RunLock, claim


def hmr_run(bag, *extra):
    cmd = HMR + ["run", str(SCENARIOS / "standard_sway.yaml"), "--bag", str(bag), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=60)


def fake_bag(d):
    """What a finished run leaves (contents are stand-ins: only the names matter here)."""
    d.mkdir()
    (d / "scenario.yaml").write_text("system: standard\n")
    (d / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (d / "run_0.mcap").write_bytes(b"\x89MCAP0\r\n")
    (d / "summary.json").write_text("{}")
    for sub in ("logs", "params", "stats"):
        (d / sub).mkdir()
        (d / sub / "plant.txt").write_text("x")
    return d


def test_overwrite_refuses_a_directory_that_is_not_a_bag(tmp_path):
    d = tmp_path / "thesis"
    d.mkdir()
    (d / "chapter5.tex").write_text("precious")
    r = hmr_run(d, "--overwrite")
    assert r.returncode == 2, r.stderr
    assert "not an hmr bag" in r.stderr and "chapter5.tex" in r.stderr
    assert (d / "chapter5.tex").read_text() == "precious"
    assert sorted(p.name for p in d.iterdir()) == ["chapter5.tex"]


def test_overwrite_refuses_a_bag_with_anything_a_run_does_not_write(tmp_path):
    d = fake_bag(tmp_path / "bag")
    (d / "notes.md").write_text("mine")
    r = hmr_run(d, "--overwrite")
    assert r.returncode == 2 and "notes.md" in r.stderr
    assert (d / "notes.md").read_text() == "mine" and (d / "run_0.mcap").exists()


def test_overwrite_refuses_a_path_that_is_a_file(tmp_path):
    f = tmp_path / "bag"
    f.write_text("a file")
    r = hmr_run(f, "--overwrite")
    assert r.returncode == 2 and "not a directory" in r.stderr
    assert f.read_text() == "a file"


def test_overwrite_refuses_the_bag_of_a_live_run_and_names_it(tmp_path):
    d = fake_bag(tmp_path / "bag")
    # A live run is a process holding the bag's run lock (hmr run holds it from before its first
    # process to its end).
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"from hmr.bagdir import RunLock; l = RunLock({str(d)!r}); print('held', flush=True); input()",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        cwd=REPO,
        start_new_session=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        r = hmr_run(d, "--overwrite")
        assert r.returncode == 2, r.stderr
        assert "in use by a live run" in r.stderr and f"pid {holder.pid}" in r.stderr
        assert (d / "run_0.mcap").exists() and (d / "logs" / "plant.txt").exists()
    finally:
        os.killpg(holder.pid, signal.SIGKILL)
        holder.wait(timeout=10)
    # once its holder is gone (however it died) the bag is a finished one again
    lock = claim(d, overwrite=True)
    try:
        assert sorted(p.name for p in d.iterdir()) == [RUN_LOCK]
    finally:
        lock.release()


def test_overwrite_replaces_a_finished_bag_and_never_follows_a_link_out_of_it(tmp_path):
    d = fake_bag(tmp_path / "bag")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.txt").write_text("keep")
    (d / "logs" / "linked").symlink_to(outside)
    (d / "profile").symlink_to(outside)
    lock = claim(d, overwrite=True)
    try:
        assert sorted(p.name for p in d.iterdir()) == [RUN_LOCK]
        assert (outside / "keep.txt").read_text() == "keep"
        # the claimant holds it: a second claim is refused
        with pytest.raises(BagDirError, match=f"in use by a live run .pid {os.getpid()}"):
            claim(d, overwrite=True)
    finally:
        lock.release()


def test_without_overwrite_a_non_empty_directory_is_refused(tmp_path):
    d = fake_bag(tmp_path / "bag")
    r = hmr_run(d)
    assert r.returncode == 2 and "--overwrite" in r.stderr
    assert (d / "run_0.mcap").exists()


def test_a_run_lock_is_released_with_its_holder(tmp_path):
    d = tmp_path / "bag"
    d.mkdir()
    lock = RunLock(d)
    assert (d / RUN_LOCK).read_text().strip() == str(os.getpid())
    with pytest.raises(BagDirError, match="in use by a live run"):
        RunLock(d)
    lock.release()
    again = RunLock(d)  # free again
    again.release()
    assert (d / RUN_LOCK).is_file()


def test_a_lock_file_that_is_a_link_is_never_written_through(tmp_path):
    """Another user's link as the run lock would have the run write its pid where it points."""
    target = tmp_path / "chapter5.tex"
    target.write_text("precious")
    d = tmp_path / "bag"
    d.mkdir()
    (d / RUN_LOCK).symlink_to(target)
    r = hmr_run(d, "--overwrite")
    assert r.returncode == 2 and "link" in r.stderr
    assert target.read_text() == "precious" and (d / RUN_LOCK).is_symlink()
    with pytest.raises(BagDirError, match="cannot be the run lock"):
        RunLock(d)
    assert target.read_text() == "precious"


def test_a_run_refused_for_its_domain_leaves_the_bag_it_would_have_replaced(tmp_path):
    from hmr_runtime.dds import DomainLease

    d = fake_bag(tmp_path / "bag")
    before = sorted(p.name for p in d.rglob("*"))
    lease = DomainLease()  # as another live run holds it
    try:
        r = hmr_run(d, "--overwrite", "--domain-id", str(lease.domain_id))
        assert r.returncode == 2 and "in use" in r.stderr
    finally:
        lease.release()
    assert sorted(p.name for p in d.rglob("*")) == before


def test_the_launcher_passes_the_run_lock_to_every_node(tmp_path, monkeypatch):
    """Nodes outlive a killed launcher for a moment (they stop on its death signal): while any of
    them runs, the bag's lock is held, so no other run can empty the directory under them."""
    import subprocess as sp

    from hmr import launcher, scenario

    seen = []

    class Popen:
        def __init__(self, cmd, **kw):
            seen.append(kw.get("pass_fds"))
            raise RuntimeError("stop here")  # (nothing is started)

    d = tmp_path / "bag"
    lock = claim(d, overwrite=False)
    fd = lock.fileno()
    for sub in ("params", "logs"):
        (d / sub).mkdir()
    try:
        run = launcher.Launcher(scenario.load(SCENARIOS / "standard_sway.yaml"), d, quiet=True)
        run.hold_fds = (fd,)
        monkeypatch.setattr(sp, "Popen", Popen)
        with pytest.raises(RuntimeError, match="stop here"):
            run._start(launcher.graph_with_recorder(run.sc, d)[0][0], {}, {})
        run.lease.release()
    finally:
        lock.release()
    assert seen == [(fd,)]
