#!/usr/bin/env bash
# The toolkit as a user installs it from a wheel (not editable, no source tree on the path):
# build the wheel, install it into a fresh venv and run play, symbolize, export and solve with it.
set -euo pipefail
REPO="$(cd "$(dirname "$0")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
DIR="${WHEEL_CHECK_DIR:-$REPO/build/wheel-check}"
rm -rf "$DIR" && mkdir -p "$DIR"
"$PYTHON" -m pip wheel -q --no-deps -w "$DIR" "$REPO"
"$PYTHON" -m venv "$DIR/venv"
"$DIR/venv/bin/pip" install -q torch==2.13.0  # the CPU build first, as the Makefile does
"$DIR/venv/bin/pip" install -q "$DIR"/*.whl
cd "$DIR"  # outside the source tree: only the installed wheel can be imported
V="$DIR/venv/bin/vis2plan"
mkdir -p run
"$V" play --episodes 2 --seed 3 --workers 1 --out run/play.h5
"$V" symbolize run/play.h5 --objects bowl,pan,stove --out run --workers 1 --plot-episodes 0
# one edge of the graph as the problem: from its source node to its destination's state
read -r INIT GOAL < <("$DIR/venv/bin/python" -c '
import json
g = json.load(open("run/symbols/graph.json"))
e = g["edges"][0]
dst = next(n for n in g["nodes"] if n["id"] == e["dst"])
print(e["src"], " & ".join(f"{o}={s}" for o, s in dst["state"].items()))')
"$V" export run --init "$INIT" --goal "$GOAL"
"$V" solve run --init "$INIT" --goal "$GOAL"
"$DIR/venv/bin/python" -c 'import sim, pathlib; p = pathlib.Path(sim.__file__); assert "site-packages" in str(p), p'
echo "wheel check passed: play, symbolize, export and solve from the installed wheel"
