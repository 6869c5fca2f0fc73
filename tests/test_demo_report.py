"""`vis2plan demo --quick` end to end (tiny settings), its report in headless Chromium, and a demo
interrupted during training that continues when rerun."""

import os
import re
import shutil
import signal
import subprocess
import sys
import time

import pytest

TINY = ["--quick", "--episodes", "4", "--steps", "30", "--trials", "1"]


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _demo(out, *extra, **kw):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # a shell's background job ignores SIGINT, and children inherit that: the demo gets Ctrl-C back
    return subprocess.Popen([sys.executable, "-m", "vis2plan.cli", "demo", "--out", str(out), *TINY, *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL), **kw)


@pytest.mark.slow
def test_interrupted_demo_continues_and_the_report_loads_in_chromium(tmp_path):
    run = tmp_path / "demo"
    p = _demo(run)
    # wait until training has started, then interrupt as a person would (Ctrl-C)
    deadline = time.time() + 600
    seen = []
    while time.time() < deadline:
        line = p.stdout.readline()
        if not line:
            break
        seen.append(line)
        if "[demo] train reachability" in line:
            p.send_signal(signal.SIGINT)
            break
    rest, _ = p.communicate(timeout=120)
    assert p.returncode != 0, "".join(seen) + rest  # it was interrupted
    assert re.search(r"\[demo\] expected total: about \d+ min", "".join(seen)), "".join(seen)
    assert not (run / "models" / "reachability.pt").exists()
    p = _demo(run)
    out, _ = p.communicate(timeout=900)
    assert p.returncode == 0, out
    for stage in ("play", "symbolize", "export", "compare", "train predictor"):
        assert f"[demo] {stage}: reusing" in out, stage
    html = (run / "report.html").read_text()
    for title in ("Dataset", "Stable states", "Object-state clusters", "Symbolic graph", "PDDL", "Planner comparison",
                  "Learned modules", "Visual plans", "Success rates", "Timings"):
        assert f">{title}</h2>" in html, title
    # the quick settings say what they can show, and the privileged oracle stands beside the policy
    success = html[html.index('<section id="success">'):]
    assert "Quick demo settings" in success and "<th>oracle (privileged)</th>" in success
    assert (run / "eval" / "results_vis2plan_astar_oracle.json").exists()
    srcs = re.findall(r'<img src="([^"]+)"', html)
    assert len(srcs) >= 10 and all((run / s).exists() for s in srcs)

    browser = _chromium()
    if browser is None:
        pytest.skip("headless Chromium is not installed (the CI set-up installs Debian's chromium package)")
    r = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                        "--disable-background-networking", "--disable-component-update", "--disable-sync",
                        f"--user-data-dir={tmp_path / 'chrome'}", "--virtual-time-budget=15000", "--dump-dom",
                        (run / "report.html").as_uri()], capture_output=True, text=True, timeout=180)
    m = re.search(r'<body[^>]*data-images="(\d+)"[^>]*data-broken="(\d+)"', r.stdout)
    assert m, r.stdout[:500] + r.stderr[-500:]
    assert int(m.group(1)) == len(srcs) and int(m.group(2)) == 0
