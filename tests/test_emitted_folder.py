"""An emitted folder as a user meets it: its README says what each file is, how to build, the call
sequence of a control loop and the arm's sizes, coordinates and task rows; its example_main.c is a
complete 200 Hz loop that builds with the emitted CMake project from a fresh copy of the folder and
runs; `cmake --install` gives a package another CMake project finds and links."""
from __future__ import annotations

import shutil
import subprocess

import pytest

from helpers import SPEC_IDS, generate, model_of




def _cmake(*args, cwd=None):
    return subprocess.run(["cmake", *args], check=True, capture_output=True, text=True, cwd=cwd)


def test_the_emitted_readme_describes_the_arm(tmp_path):
    made = generate(model_of("canterbury_arm"), tmp_path / "out")
    readme = (made.outdir / "README.md").read_text()
    for fact in ("3 joints, 4 elastic coordinates", "NQ = 7", "`CANTERBURY_ARM_MODE_B5_2` = 6",
                 "x, y, phi", "closed form", "example_main.c", "cmake -S canterbury_arm -B canterbury_arm-build",
                 "canterbury_arm_control_step", "canterbury_arm_status_string"):
        assert fact in readme, fact
    for name in set(made.files) - {"README.md"}:   # every other file is in its table
        listed = "flexarm_*.h" if name.startswith("flexarm_") and name.endswith(".h") \
            else name.rsplit(".", 1)[0]
        assert listed in readme, name


@pytest.mark.parametrize("name", SPEC_IDS)
def test_the_example_builds_with_the_emitted_cmake_from_a_fresh_copy_and_runs(name, tmp_path):
    assert shutil.which("cmake"), "cmake is needed to build the emitted CMakeLists.txt"
    made = generate(model_of(name), tmp_path / "generated")
    fresh = tmp_path / "copy"
    shutil.copytree(made.outdir, fresh)              # the folder alone, anywhere
    _cmake("-S", str(fresh), "-B", str(tmp_path / "build"), "-DCMAKE_BUILD_TYPE=Release")
    _cmake("--build", str(tmp_path / "build"))
    run = subprocess.run([str(tmp_path / "build" / f"{name}_example")], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"done: {name} ran 600 control periods" in run.stdout


def test_the_installed_package_is_found_by_another_cmake_project(tmp_path):
    made = generate(model_of("canterbury_arm"), tmp_path / "out")
    _cmake("-S", str(made.outdir), "-B", str(tmp_path / "build"), "-DCMAKE_BUILD_TYPE=Release")
    _cmake("--build", str(tmp_path / "build"))
    _cmake("--install", str(tmp_path / "build"), "--prefix", str(tmp_path / "prefix"))
    user = tmp_path / "user"
    user.mkdir()
    (user / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.10)\nproject(user C)\n"
        "find_package(canterbury_arm CONFIG REQUIRED)\n"
        "add_executable(user main.c)\ntarget_link_libraries(user PRIVATE canterbury_arm::canterbury_arm)\n")
    (user / "main.c").write_text(
        '#include <stdio.h>\n#include "canterbury_arm_control.h"\n'
        "int main(void)\n{\n    canterbury_arm_control_params p;\n"
        "    canterbury_arm_control_default_params(&p);\n"
        '    printf("%s\\n", canterbury_arm_status_string(CANTERBURY_ARM_CONTROL_OK));\n'
        "    return 0;\n}\n")
    _cmake("-S", str(user), "-B", str(user / "build"), f"-DCMAKE_PREFIX_PATH={tmp_path / 'prefix'}")
    _cmake("--build", str(user / "build"))
    out = subprocess.run([str(user / "build" / "user")], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "success"
