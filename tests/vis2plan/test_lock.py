"""One writer at a time (issue 49 item 5): a run or output file being written refuses a second
writer in one line naming the holder; the lock dies with its holder, even by SIGKILL."""

import os
import signal
import subprocess
import sys

import pytest

from vis2plan.cli import main
from vis2plan.lock import InUseError, hold, lock_path


def test_a_second_holder_is_refused_and_the_lock_file_goes_with_the_first(tmp_path):
    target = tmp_path / "run"
    with hold(target, "symbolize"):
        assert lock_path(target).exists() and not target.exists()
        with pytest.raises(InUseError, match=rf"in use by pid {os.getpid()} \(vis2plan symbolize\)"):
            with hold(target, "train"):
                pass
    assert not lock_path(target).exists()
    with hold(target, "train"):  # free again
        pass


def test_a_command_is_refused_while_another_process_writes_its_run_and_not_after_a_sigkill(tmp_path, capsys):
    run = tmp_path / "run"
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time\nfrom vis2plan.lock import hold\n"
         "with hold(sys.argv[1], 'symbolize'):\n    print('held', flush=True)\n    time.sleep(60)\n", str(run)],
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        for argv in (["symbolize", str(tmp_path / "p.h5"), "--objects", "bowl", "--out", str(run)],
                     ["train", str(run), "--what", "policy"]):
            assert main(argv) == 2
            err = capsys.readouterr().err
            assert f"{run} is in use by pid {holder.pid} (vis2plan symbolize)" in err and "Traceback" not in err
            assert len(err.strip().splitlines()) == 1
        assert not run.exists()  # the loser touched nothing
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert lock_path(run).exists()  # a SIGKILL leaves the file, not the lock
    assert main(["train", str(run)]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert not lock_path(run).exists()
