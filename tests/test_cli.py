"""The CLI's edge: bad scenario input is refused before any process starts, naming the key, with
exit code 2 (no DDS: nothing is started)."""

import subprocess

import pytest
from conftest import HMR, REPO, SCENARIOS


@pytest.mark.parametrize(
    "sets,key",
    [
        (["plant.mass_t=-1"], "plant.mass_t"),
        (["system=warp_drive"], "system"),
        (["duration_s=.nan"], "duration_s"),
        (["excitation.amplitude_kn=big"], "excitation.amplitude_kn"),
        (["no_such.key=1"], "no_such.key"),
    ],
)
def test_bad_scenario_input_exits_2_before_anything_starts(tmp_path, sets, key):
    bag = tmp_path / "never"
    cmd = HMR + ["run", str(SCENARIOS / "standard_sway.yaml"), "--bag", str(bag)]
    for s in sets:
        cmd += ["--set", s]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=60)
    assert r.returncode == 2
    assert key in r.stderr
    assert not bag.exists()


def test_bad_scenario_file_exits_2(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("system: standard\nplant:\n  mass_t: -3\n")
    r = subprocess.run(
        HMR + ["run", str(f), "--bag", str(tmp_path / "b")], capture_output=True, text=True, cwd=REPO, timeout=60
    )
    assert r.returncode == 2 and "plant.mass_t = -3" in r.stderr


def test_a_node_killed_by_a_signal_is_said_so():
    """A segfault or an out-of-memory kill leaves no traceback in the node's log: the launcher names
    the signal (a negative returncode), not 'exit code -11'."""
    from hmr.launcher import exit_words

    assert exit_words(-11) == "killed by SIGSEGV" and exit_words(-9) == "killed by SIGKILL"
    assert exit_words(3) == "exit code 3" and exit_words(-200) == "killed by signal 200"
