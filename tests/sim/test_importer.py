"""`vis2plan import`'s refusals, which need no simulator: each one line, nothing written.
(The LIBERO round trip is in tests/sim/libero/test_import.py.)"""

from __future__ import annotations

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

from vis2plan.cli import main

SCENE9 = "libero/libero/bddl_files/libero_90/KITCHEN_SCENE9_turn_on_the_stove.bddl"


def _file(path, bddl=SCENE9, states=True, frames=4, width=90):
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        if bddl is not None:
            data.attrs["bddl_file_name"] = bddl
            data.attrs["env_args"] = json.dumps({"type": 1, "bddl_file": bddl, "env_kwargs": {}})
        g = data.create_group("demo_0")
        g.create_dataset("actions", data=np.zeros((frames, 7)))
        if states:
            g.create_dataset("states", data=np.zeros((frames, width)))
        g.create_dataset("obs/agentview_rgb", data=np.zeros((frames, 32, 32, 3), np.uint8))
    return path


def _one_error(capsys) -> str:
    lines = [ln for ln in capsys.readouterr().err.replace("\r", "\n").splitlines()
             if ln.strip() and not ln.startswith("import:")]
    assert len(lines) == 1 and "Traceback" not in lines[0], lines
    return lines[0]


@pytest.mark.parametrize("case, expect", [
    ("no_states", "has no 'states' dataset"),
    ("another_scene", "KITCHEN_SCENE3_turn_on_the_stove.bddl, not of KITCHEN_SCENE9"),
    ("unnamed_scene", "names no BDDL problem"),
    ("not_hdf5", "not a readable HDF5 file (file signature not found)"),
    ("directory", "src.hdf5: a directory, not an HDF5 file"),
    ("no_demos", "no demo_<i> groups"),
])
def test_bad_files_are_refused_in_one_line_that_names_the_problem(tmp_path, capsys, case, expect):
    src = tmp_path / "src.hdf5"
    if case == "no_states":
        _file(src, states=False)
    elif case == "another_scene":
        _file(src, bddl=SCENE9.replace("KITCHEN_SCENE9", "KITCHEN_SCENE3"))
    elif case == "unnamed_scene":
        _file(src, bddl=None)
    elif case == "not_hdf5":
        src.write_text("not a dataset")
    elif case == "directory":
        src.mkdir()
    else:
        with h5py.File(src, "w") as f:
            f.create_group("data")
    out = tmp_path / "play.h5"
    assert main(["import", str(src), "--world", "libero", "--out", str(out)]) == 2
    err = _one_error(capsys)
    assert err.startswith("vis2plan import: error:") and expect in err, err
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["src.hdf5"]


def test_the_file_being_imported_is_never_the_output(tmp_path, capsys):
    src = _file(tmp_path / "src.hdf5")
    before = src.read_bytes()
    assert main(["import", str(src), "--out", str(src)]) == 2
    assert "is the file being imported" in _one_error(capsys) and src.read_bytes() == before


def test_without_libero_a_good_file_gets_the_install_line(tmp_path):
    """LIBERO hidden from the import system (it is absent in .venv anyway), two workers: one line."""
    src = _file(tmp_path / "src.hdf5")
    code = ("import sys; sys.modules['libero'] = None; sys.modules['libero.libero'] = None; "
            "from vis2plan.cli import main; sys.exit(main(sys.argv[1:]))")
    out = tmp_path / "play.h5"
    p = subprocess.run([sys.executable, "-c", code, "import", str(src), "--out", str(out), "--workers", "2"],
                       capture_output=True, text=True, timeout=120)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and "make install-libero" in lines[0], p.stderr
    assert not out.exists()
