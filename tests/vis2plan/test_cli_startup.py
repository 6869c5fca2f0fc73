"""The command line starts light: parsing arguments imports no heavy library."""

import subprocess
import sys

HEAVY = ("torch", "sklearn", "mujoco", "matplotlib", "unified_planning", "cv2", "h5py")


def test_parsing_arguments_imports_no_heavy_library():
    code = ("import sys\n"
            "from vis2plan.cli import build_parser\n"
            "p = build_parser()\n"
            "for argv in (['play'], ['symbolize', 'x.h5', '--objects', 'a', '--out', 'r'], ['graph', 'r'],\n"
            "             ['export', 'r', '--goal', 'a=s0'], ['solve', 'r', '--goal', 'a=s0', '--timeout', '5'],\n"
            "             ['compare', 'r', '--planners', 'astar,pyperplan'],\n"
            "             ['train', 'r'], ['plan', 'r', '--from', 'demo_0:1', '--goal', 'a=s0'], ['eval', 'r'],\n"
            "             ['demo'], ['report', 'r']):\n"
            "    p.parse_args(argv)\n"
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_a_missing_run_is_one_line_without_heavy_imports():
    code = ("import sys\n"
            "from vis2plan.cli import main\n"
            "rc = main(['export', '/no/such/run', '--goal', 'a=s0'])\n"
            f"print(rc, sorted(m for m in {HEAVY!r} if m in sys.modules))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "2 []"
    assert r.stderr.strip() == "vis2plan export: error: run directory /no/such/run does not exist"


def test_commands_take_typed_settings_with_their_parsers_defaults():
    import pytest

    from grounding.config import EvalConfig
    from vis2plan.commands import settings

    s = settings("eval", run="runs/x", trials=2)
    assert s.trials == 2 and s.views == EvalConfig.views and s.tasks == EvalConfig.tasks
    assert s.retry_after is None and s.budget_short is None  # unset: the run's world's, else EvalConfig's
    assert s.func.__module__ == "vis2plan.commands.eval"
    with pytest.raises(TypeError, match="no setting 'trails'"):
        settings("eval", run="runs/x", trails=2)
    with pytest.raises(TypeError, match="needs objects"):
        settings("symbolize", play="p.h5", out="r")


def test_a_file_given_as_the_run_says_so(tmp_path, capsys):
    from vis2plan.cli import main

    play = tmp_path / "play.h5"
    play.write_bytes(b"")
    assert main(["train", str(play)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"vis2plan train: error: {play} is a file, not a run directory (a play file: "
                   "`vis2plan symbolize FILE --objects ... --out RUN` makes a run of it)")


def test_eval_says_a_wrong_task_or_world_before_the_heavy_imports(small_symbols):
    for argv, says in ((["--tasks", "nope"], "unknown task 'nope'"), (["--world", "libero"], "recorded in the kitchen")):
        code = ("import sys\n"
                "from vis2plan.cli import main\n"
                f"rc = main(['eval', {str(small_symbols)!r}, *{argv!r}])\n"
                "print(rc, sorted(m for m in ('torch', 'sklearn', 'matplotlib', 'unified_planning') if m in sys.modules))\n")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        assert r.stdout.strip() == "2 []" and says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
