"""Packaging: pyproject, environment.yml and constraints.txt agree; CI and README keep their promises."""

import re
import tomllib
from pathlib import Path

import pytest
import yaml
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def declared_requirements():
    project = PYPROJECT["project"]
    requirements = [Requirement(r) for r in project["dependencies"]]
    for extra in project["optional-dependencies"].values():
        requirements += [Requirement(r) for r in extra if not r.startswith("flexlab[")]
    return {canonicalize_name(r.name): r for r in requirements}


def conda_requirements():
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    specs = [d for d in env["dependencies"] if isinstance(d, str)]
    found = {}
    for spec in specs:
        name, _, bound = re.match(r"([A-Za-z0-9_.\-]+)(>=)?(.*)", spec).groups()
        if name not in ("python", "pip"):
            found[canonicalize_name(name)] = bound
    return found


def pinned_versions():
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version
    return pins


def test_environment_yml_lists_the_same_dependencies_with_the_same_bounds():
    declared = declared_requirements()
    conda = conda_requirements()
    assert set(conda) == set(declared)
    for name, requirement in declared.items():
        lower = [s.version for s in requirement.specifier if s.operator == ">="]
        assert conda[name] == (lower[0] if lower else ""), name


def test_python_requirement_matches():
    assert PYPROJECT["project"]["requires-python"] == ">=3.11"
    env = yaml.safe_load((ROOT / "environment.yml").read_text())
    assert "python>=3.11" in env["dependencies"]


def test_constraints_pin_every_dependency_within_its_bounds():
    pins = pinned_versions()
    for name, requirement in declared_requirements().items():
        assert name in pins, f"{name} is not pinned in constraints.txt"
        assert requirement.specifier.contains(pins[name]), f"{name}=={pins[name]} violates {requirement}"


def test_ci_calls_the_readme_test_command():
    assert re.search(r"^make test$", (ROOT / ".ci" / "run").read_text(), re.M)
    readme = (ROOT / "README.md").read_text()
    assert "make lab" in readme and "make test" in readme


def test_readme_task_map_names_every_notebook():
    readme = (ROOT / "README.md").read_text()
    for notebook in sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        assert notebook.name in readme, f"README's task map misses {notebook.name}"


@pytest.mark.parametrize("pattern", [".ipynb_checkpoints/", ".venv/", "build/", "flexlab-results.json"])
def test_build_products_are_ignored(pattern):
    assert pattern in (ROOT / ".gitignore").read_text().split()


def test_every_pin_installs_on_every_python_the_readme_promises():
    """The README promises Python 3.11 or newer: no pinned package may ask for more (soupsieve 4 asks for 3.11.5,
    which Debian 12's Python 3.11.2 is not: a student's make setup, and the hub image, failed on it)."""
    from importlib import metadata

    from packaging.specifiers import SpecifierSet

    promised = PYPROJECT["project"]["requires-python"]
    assert promised == ">=3.11"
    pins = {}
    for path in (ROOT / "constraints.txt", ROOT / "hub" / "requirements.txt"):
        for line in path.read_text().splitlines():
            if "==" in line and not line.lstrip().startswith("#"):
                name, version = line.split("#")[0].strip().split("==")
                pins[canonicalize_name(name)] = version
    refused = []
    for dist in metadata.distributions():
        name = canonicalize_name(dist.metadata["Name"])
        if pins.get(name) == dist.version and dist.metadata.get("Requires-Python"):
            if not SpecifierSet(dist.metadata["Requires-Python"]).contains("3.11.0"):
                refused.append(f"{name}=={dist.version} (Requires-Python {dist.metadata['Requires-Python']})")
    assert not refused, refused
