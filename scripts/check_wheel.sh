#!/usr/bin/env sh
# The wheel as a user gets it: build it, install it into a fresh virtual environment (its
# dependencies from the package index), and from a directory outside the source tree generate,
# compile, simulate and tune the paper's arm, verify a flexible arm, import a URDF robot and
# generate and compile the spatial arm it makes.
set -eu
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
python3 -m pip wheel --quiet --no-deps -w "$WORK/dist" "$ROOT"
python3 -m venv "$WORK/venv"
"$WORK/venv/bin/python" -m pip install --quiet "$WORK"/dist/flexarm-*.whl
mkdir "$WORK/elsewhere"
cp "$ROOT/robot_specs/canterbury_arm.yaml" "$ROOT/robot_specs/two_link_flexible.yaml" "$WORK/elsewhere/"
cp "$ROOT/robot_specs/scenarios/paper_fixed.yaml" "$WORK/elsewhere/"
cd "$WORK/elsewhere"
FLEXARM="$WORK/venv/bin/flexarm"
export FLEXARM_CACHE="$WORK/cache"
"$WORK/venv/bin/python" -c "import flexarm, sys; assert 'site-packages' in flexarm.__file__, flexarm.__file__"
"$FLEXARM" generate canterbury_arm.yaml -o out
cc -std=c99 -Wall -Wextra -Werror -pedantic -c -I out out/*.c
"$FLEXARM" simulate canterbury_arm.yaml --scenario paper_fixed.yaml --duration 1 --json run.json
"$FLEXARM" verify two_link_flexible.yaml --pose 0.3,0.8
"$FLEXARM" tune canterbury_arm.yaml --scenario paper_fixed.yaml -o tuned.yaml --json tuned.json
"$FLEXARM" simulate canterbury_arm.yaml --scenario tuned.yaml --duration 1 --json tuned_run.json
"$FLEXARM" fmu canterbury_arm.yaml --kind cs --scenario paper_fixed.yaml --fmi 3 -o arm.fmu
URDF="$(python3 -c "import importlib.metadata as m; print(m.distribution('example-robot-data').locate_file('cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf'))")"
"$FLEXARM" import-urdf "$URDF" --tip tool0 --flexible forearm_link:EI=1.53e4,EIz=1.53e4 -o ur5.yaml
"$FLEXARM" check ur5.yaml > ur5_check.txt
"$FLEXARM" generate ur5.yaml -o ur5_out
cc -std=c99 -Wall -Wextra -Werror -pedantic -c -I ur5_out ur5_out/*.c
echo "wheel check passed: generate, compile, simulate, verify and tune from an installed wheel; a URDF robot imported, generated and compiled"
