"""The user documentation (docs/, built by MkDocs from mkdocs.yml):

1. the generated reference pages (spec.md, scenario.md, c_api.md) are what docs/gen_reference.py
   writes from flexarm's own tables today;
2. no page points outside the repository: no ../shared, no CONVENTIONS.md, no http(s) address,
   and every relative link lands on a file of docs/;
3. the tutorial is true: its spec, scenario, CMakeLists.txt and main.c (the blocks marked
   `<!-- test: file NAME -->`) are written into a fresh folder, its commands (`<!-- test: run -->`)
   run there, among them the strict C99 build of main.c, and what they print is what the
   tutorial says (`<!-- test: stdout -->`: `...` skips lines, numbers agree to their last printed digit, or to 0.2%);
4. every option of every command is on its command's page;
5. `mkdocs build --strict` succeeds (mkdocs comes with the test extras: no skip).
"""
from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.rglob("*.md"))
STRICT_C = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
TIMEOUT = 600   # s, for any one command of the tutorial


def _generator():
    """docs/gen_reference.py as a module (imported without writing docs/__pycache__)."""
    spec = importlib.util.spec_from_file_location("flexarm_docs_gen_reference",
                                                  DOCS / "gen_reference.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module     # its dataclasses look their module up there
    saved, sys.dont_write_bytecode = sys.dont_write_bytecode, True
    try:
        spec.loader.exec_module(module)
    finally:
        sys.dont_write_bytecode = saved
    return module


# -- 1. the generated pages are current ---------------------------------------------------


def test_reference_pages_are_current(tmp_path):
    gen = _generator()
    assert gen.main(["--out", str(tmp_path)]) == 0, "docs/gen_reference.py failed (see stderr)"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(gen.PAGES)
    stale = [name for name in gen.PAGES
             if not (DOCS / name).is_file()
             or (DOCS / name).read_text(encoding="utf-8") != (tmp_path / name).read_text(encoding="utf-8")]
    assert not stale, (f"docs/{', docs/'.join(stale)} not current: run python docs/gen_reference.py "
                       "(or sh scripts/build_docs.sh) and commit the result")


# -- 2. nothing points outside the repository ----------------------------------------------

MARKDOWN_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE_LINK = re.compile(r"^\s*\[[^\]]+\]:\s*(\S+)", re.M)
HTML_LINK = re.compile(r"""(?:href|src)\s*=\s*["']([^"']+)["']""", re.I)
FENCE = re.compile(r"^(```|~~~).*?^\1", re.M | re.S)


def _links(text):
    prose = FENCE.sub("", text)                 # code blocks hold code, not links
    prose = re.sub(r"`[^`\n]*`", "", prose)     # nor do code spans
    return (MARKDOWN_LINK.findall(prose) + REFERENCE_LINK.findall(prose)
            + HTML_LINK.findall(prose))


def test_pages_exist():
    names = {p.relative_to(DOCS).as_posix() for p in PAGES}
    expected = {"index.md", "physics.md", "tutorial.md", "spec.md", "scenario.md", "c_api.md"} | {
        f"commands/{c}.md" for c in ("check", "generate", "simulate", "sweep", "verify", "schema")}
    assert expected <= names, f"missing pages: {sorted(expected - names)}"


@pytest.mark.parametrize("path", [*PAGES, DOCS / "gen_reference.py", ROOT / "mkdocs.yml"],
                         ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_pointer_outside_the_repository(path):
    text = path.read_text(encoding="utf-8")
    for forbidden in ("../shared", "CONVENTIONS"):
        assert forbidden not in text, f"{path.relative_to(ROOT)} mentions {forbidden!r}"
    addresses = re.findall(r"\b(?:https?|ftp)://\S+", text, re.I)
    assert not addresses, (f"{path.relative_to(ROOT)} holds web addresses {addresses}: cite by "
                           "title, link within docs/")
    if path.suffix != ".md":
        return
    for target in _links(text):
        assert not re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I), \
            f"{path.relative_to(ROOT)}: link {target!r} is not relative"
        file_part = target.split("#", 1)[0]
        if not file_part:
            continue                            # an anchor on the same page
        assert not file_part.startswith("/"), f"{path.relative_to(ROOT)}: absolute link {target!r}"
        resolved = (path.parent / file_part).resolve()
        assert resolved.is_relative_to(DOCS.resolve()), \
            f"{path.relative_to(ROOT)}: link {target!r} leaves docs/"
        assert resolved.is_file(), f"{path.relative_to(ROOT)}: link {target!r} to a missing file"


# -- 3. the tutorial runs as written --------------------------------------------------------

TEST_BLOCK = re.compile(r"^<!-- test: (?P<what>[^>]+?) -->\n(?P<fence>```|~~~)[^\n]*\n"
                        r"(?P<body>.*?)\n(?P=fence)[ \t]*$", re.M | re.S)
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def tutorial_blocks():
    """[(what, body)] of the tutorial's marked blocks, in the page's order."""
    text = (DOCS / "tutorial.md").read_text(encoding="utf-8")
    blocks = [(m["what"].strip(), m["body"]) for m in TEST_BLOCK.finditer(text)]
    markers = len(re.findall(r"<!-- test:", text))
    assert len(blocks) == markers, "a `<!-- test: ... -->` line not directly before a fenced block"
    return blocks


def _same_token(expected: str, actual: str) -> bool:
    """A printed number matches to its last printed digit (1.5 units of it, for rounding), or to
    0.2% for numbers of many digits, as a wall time or a run on another machine's libm varies."""
    if expected == actual:
        return True
    if NUMBER.sub("#", expected) != NUMBER.sub("#", actual):
        return False
    for e, a in zip(NUMBER.findall(expected), NUMBER.findall(actual)):
        decimals = len(e.split(".")[1].split("e")[0].split("E")[0]) if "." in e else 0
        tolerance = max(1.5 * 10.0 ** -decimals, 2e-3 * abs(float(e)))
        if abs(float(e) - float(a)) > tolerance:
            return False
    return True


def _same_line(expected: str, actual: str) -> bool:
    e, a = expected.split(), actual.split()
    return len(e) == len(a) and all(_same_token(x, y) for x, y in zip(e, a))


def output_mismatch(expected: str, actual: str):
    """None when `actual` is what `expected` says (`...` lines skip any lines), else why not."""
    want, got = expected.splitlines(), actual.splitlines()
    i, skipping = 0, False
    for line in want:
        if line.strip() == "...":
            skipping = True
            continue
        if skipping:
            while i < len(got) and not _same_line(line, got[i]):
                i += 1
        if i >= len(got) or not _same_line(line, got[i]):
            near = got[i] if i < len(got) else "(end of output)"
            return f"expected {line!r}, got {near!r}"
        i, skipping = i + 1, False
    if not skipping and i < len(got):
        return f"unexpected line {got[i]!r}"
    return None


def test_output_matcher():
    assert output_mismatch("a 1.00\n...\nb +0.031", "a 1.004\nx\ny\nb 0.030") is None
    assert output_mismatch("a 1.00", "a 1.10") is not None
    assert output_mismatch("...\nb 2", "a\nb 2\nc") is not None
    assert output_mismatch("...\nb 2\n...", "a\nb 2\nc") is None


def test_tutorial_builds_and_runs(tmp_path):
    blocks = tutorial_blocks()
    files = [what.split(None, 1)[1] for what, _ in blocks if what.startswith("file ")]
    runs = [body for what, body in blocks if what == "run"]
    assert "tutorial_arm.yaml" in files and "main.c" in files and "CMakeLists.txt" in files
    assert any("flexarm generate" in r for r in runs)
    builds = [line for r in runs for line in r.splitlines()
              if re.match(r"\s*cc\s", line) and "main.c" in line]
    assert builds, "the tutorial builds main.c with cc"
    for line in builds:
        missing = [flag for flag in STRICT_C if flag not in line.split()]
        assert not missing, f"the tutorial's build lacks {missing}: {line}"
    assert shutil.which("cmake"), "cmake is needed (scripts/test.sh installs it)"

    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    last = None
    for what, body in blocks:
        if what.startswith("file "):
            (tmp_path / what.split(None, 1)[1]).write_text(body + "\n", encoding="utf-8")
        elif what == "run":
            result = subprocess.run(["sh", "-e", "-c", body], cwd=tmp_path, env=env,
                                    capture_output=True, text=True, timeout=TIMEOUT)
            assert result.returncode == 0, (f"the tutorial's\n{body}\nexited "
                                            f"{result.returncode}:\n{result.stdout}\n{result.stderr}")
            last = (body, result.stdout)
        elif what == "stdout":
            assert last is not None, "a stdout block before any run block"
            problem = output_mismatch(body, last[1])
            assert problem is None, (f"the tutorial's\n{last[0]}\nprinted\n{last[1]}\nnot what the "
                                     f"tutorial says: {problem}")
        else:
            pytest.fail(f"unknown tutorial block marker 'test: {what}'")
    assert (tmp_path / "arm_loop").is_file() and (tmp_path / "build" / "arm_loop").is_file()


# -- 4. the command pages cover the command line --------------------------------------------


def test_every_option_is_documented():
    from flexarm.cli import _build_parser

    parser = _build_parser()
    commands = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, sub in commands.choices.items():
        page = DOCS / "commands" / f"{name}.md"
        assert page.is_file(), f"no page docs/commands/{name}.md for `flexarm {name}`"
        text = page.read_text(encoding="utf-8")
        assert f"flexarm {name}" in text
        for action in sub._actions:
            if action.dest == "help":
                continue
            shown = max(action.option_strings, key=len) if action.option_strings \
                else action.dest.upper()
            assert f"`{shown}" in text, f"docs/commands/{name}.md does not document {shown}"
        for code in ("| 0 |", "| 1 |", "| 2 |"):
            assert code in text, f"docs/commands/{name}.md: exit code {code} missing"


# -- 5. the site builds without a warning ---------------------------------------------------


def test_mkdocs_build_strict(tmp_path):
    result = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                             "--config-file", str(ROOT / "mkdocs.yml"),
                             "--site-dir", str(tmp_path / "site")],
                            cwd=ROOT, capture_output=True, text=True, timeout=TIMEOUT)
    output = result.stdout + result.stderr
    assert "No module named mkdocs" not in output, \
        "mkdocs is not installed: pip install mkdocs (it belongs to the test extras)"
    assert result.returncode == 0 and "WARNING" not in output, output
    for page in ("index", "physics", "tutorial", "spec", "scenario", "c_api", "commands/check"):
        assert (tmp_path / "site" / f"{page}.html").is_file(), f"{page}.html not built"
