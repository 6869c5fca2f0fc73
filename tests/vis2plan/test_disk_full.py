"""A full disk (issue 49 item 4): one line that says so, and nothing half-written left behind
(the failure injected where the writes happen: no small file system is needed)."""

import errno

import numpy as np
import pytest

from sim.files import replacing
from sim.playdata import PlayWriter
from vis2plan.cli import main


def _full(*_, **__):
    raise OSError(errno.ENOSPC, "No space left on device")


def test_symbolize_on_a_full_disk_is_one_line_and_leaves_no_partial_file(tiny_play, tmp_path, capsys, monkeypatch):
    real = np.savez

    def write_then_fail(file, *a, **k):  # the way a disk fills: part of the file is written first
        real(file, *a, **k)
        raise OSError(errno.ENOSPC, "No space left on device", str(file))

    monkeypatch.setattr(np, "savez", write_then_fail)
    run = tmp_path / "run"
    assert main(["symbolize", str(tiny_play), "--objects", "bowl,pan,stove", "--out", str(run), "--workers", "1",
                 "--plot-episodes", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]  # after the progress bar
    assert err.startswith("vis2plan symbolize: error: no space left on the device writing ")
    assert err.split(" writing ")[1].split(";")[0].endswith("/demo_0.npz") and "Traceback" not in err
    assert not [p for p in tmp_path.rglob("*") if ".tmp" in p.name]
    assert not (run / "symbols").exists()


def test_a_play_file_or_a_replaced_file_is_never_left_half_written(tmp_path):
    with pytest.raises(OSError):
        with PlayWriter(tmp_path / "p.h5", "env", {}, {"bowl": 1}, {"bowl": ["s0"]}, ["a"]):
            _full()
    with pytest.raises(OSError):
        with replacing(tmp_path / "x.npz") as tmp:
            tmp.write_bytes(b"part")
            _full()
    assert list(tmp_path.iterdir()) == []


def test_a_disk_full_error_from_h5py_is_recognised_by_its_message():
    from vis2plan.cli import _disk_full

    h5 = OSError("Can't write data (file write failed: time = Thu, errno = 28, error message = 'No space left "
                 "on device')")
    assert _disk_full(h5).startswith("no space left on the device")
    try:
        try:
            raise h5
        except OSError:
            raise RuntimeError("closing failed")  # the cleanup's own error, the full disk its context
    except RuntimeError as e:
        assert _disk_full(e)
    assert _disk_full(OSError(errno.EACCES, "Permission denied")) == ""
