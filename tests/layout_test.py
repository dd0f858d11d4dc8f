"""The package's maps stay true: the README's contributor map and the course's layer list, held to the tree.

Each names every module of its folder, and nothing that is not there; the course's layers are also held to the
imports themselves (a module imports only from its own layer or below, and from the lab).
"""

import ast
import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COURSE = ROOT / "flexlab" / "course"


def contributor_map():
    """Folder -> the text of its rows in the README's map (the code block under "For contributors")."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("## For contributors", 1)[1].split("```", 2)[1]
    rows, folder = {}, None
    for line in block.splitlines():
        if line[:1] not in (" ", ""):
            folder, line = line.split(None, 1)[0], line.split(None, 1)[1] if len(line.split(None, 1)) > 1 else ""
        if folder:
            rows[folder] = rows.get(folder, "") + " " + line
    return rows


def tracked_files():
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout.split()
    return [Path(p) for p in listed if (ROOT / p).exists()]


def test_the_contributor_map_names_every_module_and_only_modules_that_exist():
    rows = contributor_map()
    files = tracked_files()
    for folder in ("flexlab/", "flexlab/course/", "benchmarks/"):
        text = rows[folder]
        there = {p.name for p in files if str(p.parent) + "/" == folder and p.suffix == ".py"
                 and p.name not in ("__init__.py", "__main__.py", "_common.py")}
        there |= {p.parts[len(Path(folder).parts)] + "/" for p in files  # subpackages (those with a row of
                  if str(p).startswith(folder) and len(p.parts) > len(Path(folder).parts) + 1  # their own aside)
                  and p.suffix == ".py" and folder + p.parts[len(Path(folder).parts)] + "/" not in rows}
        named = set(re.findall(r"\b([a-z_0-9]+\.py)\b", text)) | set(re.findall(r"\b([a-z_]+/)", text))
        missing = sorted(there - named)
        assert not missing, f"the README's map of {folder} does not name {missing}"
        for name in named:
            if name.endswith(".py") and name not in there:
                nested = [p for p in files if str(p).startswith(folder) and p.name == name]
                assert nested, f"the README's map of {folder} names {name}, which is not there"
    top = {p.parts[0] + "/" for p in files if len(p.parts) > 1 and not p.parts[0].startswith(".")}
    assert top <= set(rows), f"the README's map does not name the folders {sorted(top - set(rows))}"


def course_layers():
    """Module name -> layer number, from the numbered list in flexlab/course/__init__.py."""
    doc = ast.get_docstring(ast.parse((COURSE / "__init__.py").read_text(encoding="utf-8")))
    layers = {}
    for number, text in re.findall(r"^(\d+)\. (.*?)(?=^\d+\. |\Z)", doc, re.M | re.S):
        for name in re.findall(r":mod:`\.([a-z_]+)`", text):
            layers[name] = int(number)
    return layers


def top_of(path):
    """The course's top-level module or subpackage that ``path`` belongs to (``text``, ``grading``, ...)."""
    return Path(path.relative_to(COURSE).parts[0]).stem


def course_modules():
    return sorted({top_of(p) for p in COURSE.rglob("*.py") if p != COURSE / "__init__.py"})


def imported_course_modules(path):
    """The course's top-level modules and subpackages that ``path`` imports, at any depth of the file."""
    package = list(path.relative_to(ROOT).with_suffix("").parts)
    package = package[:-1]  # a module's package (an __init__'s own package is its folder: the same)
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if not isinstance(node, ast.ImportFrom):
            continue
        if node.level:
            base = package[: len(package) - node.level + 1]
            absolute = base + (node.module.split(".") if node.module else [])
        else:
            absolute = (node.module or "").split(".")
        if absolute[:2] != ["flexlab", "course"]:
            continue
        found.update(absolute[2:3] or [a.name for a in node.names])
    return found


def test_the_course_layer_list_names_every_module_and_imports_go_only_downward():
    layers = course_layers()
    modules = course_modules()
    assert sorted(layers) == modules, (f"flexlab/course/__init__.py's layers lack {sorted(set(modules) - set(layers))}"
                                       f" and name {sorted(set(layers) - set(modules))}, which are not there")
    upward = []
    for path in COURSE.rglob("*.py"):
        if path == COURSE / "__init__.py":
            continue
        own = top_of(path)
        for other in imported_course_modules(path):
            if other in layers and other != own and layers[other] > layers[own]:
                upward.append(f"{path.relative_to(ROOT)} imports {other} (layer {layers[other]} above {layers[own]})")
    assert not upward, upward


#: Tests of the course's whole path rather than of one module (the edition to the LMS import; a hostile class).
WHOLE_PATH_TESTS = {"course/course_path_test.py", "course/hostile_class_test.py"}


def test_the_course_tests_mirror_the_course_modules():
    """tests/course/ has a test file for every module of flexlab/course/ (a package's modules may share one, named
    after the package), and no test file named after a module that is not there."""
    tests = ROOT / "tests"
    have = {str(p.relative_to(tests)) for p in (tests / "course").rglob("*_test.py")}
    expected = set()
    for path in COURSE.rglob("*.py"):
        if path.name == "__init__.py":
            continue
        relative = path.relative_to(COURSE).with_suffix("")
        own = f"course/{relative}_test.py"
        package = f"course/{relative.parent}_test.py"  # records/lms/canvas.py: records/lms_test.py
        expected.add(package if own not in have and package in have else own)
    missing = sorted(expected - have)
    assert not missing, f"course modules without their test file: {missing}"
    stray = sorted(have - expected - WHOLE_PATH_TESTS)
    assert not stray, f"test files named after no course module: {stray}"
