"""Packaging: the Pythons admitted, the mujoco range shared by pyproject and CMake, the license, extras."""

import ast
import pathlib
import re
import shutil
import subprocess
import sys
import tomllib

import pytest
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet

ROOT = pathlib.Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
CMAKE = (ROOT / "CMakeLists.txt").read_text()

#: standard-library modules removed in Python 3.12 and 3.13 (PEP 594, PEP 632, imp)
REMOVED_MODULES = {
    "imp", "distutils", "asynchat", "asyncore", "smtpd", "aifc", "audioop", "cgi", "cgitb", "chunk",
    "crypt", "imghdr", "mailcap", "msilib", "nis", "nntplib", "ossaudiodev", "pipes", "sndhdr", "spwd",
    "sunau", "telnetlib", "uu", "xdrlib", "lib2to3",
}  # fmt: skip
#: attributes removed in 3.12-3.14 (module, name)
REMOVED_NAMES = {
    ("ast", "Num"), ("ast", "Str"), ("ast", "Bytes"), ("ast", "NameConstant"), ("ast", "Ellipsis"),
    ("configparser", "SafeConfigParser"), ("unittest", "findTestCases"), ("unittest", "makeSuite"),
    ("pkgutil", "ImpImporter"), ("pkgutil", "find_loader"), ("pkgutil", "get_loader"),
    ("locale", "resetlocale"), ("typing", "io"), ("typing", "re"),
}  # fmt: skip


def _python_files():
    for folder in ("auv_env", "controllers", "benchmarks", "tests"):
        yield from (ROOT / folder).rglob("*.py")


def test_requires_python_admits_every_current_python():
    spec = SpecifierSet(PYPROJECT["project"]["requires-python"])
    assert str(spec) == ">=3.11"
    for version in ("3.11", "3.12", "3.13", "3.14", "3.20"):
        assert version in spec
    assert "3.10" not in spec
    # one wheel for every Python 3: the plugin links libmujoco, not libpython
    assert PYPROJECT["tool"]["scikit-build"]["wheel"]["py-api"] == "py3"
    assert "Python" not in re.sub(r"find_package\(Python[^)]*\)|\$\{Python_EXECUTABLE\}", "", CMAKE)


def test_no_source_file_uses_what_newer_pythons_removed():
    found = []
    for path in _python_files():
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found += [(path, a.name) for a in node.names if a.name.split(".")[0] in REMOVED_MODULES]
            elif isinstance(node, ast.ImportFrom) and node.module:
                if node.module.split(".")[0] in REMOVED_MODULES:
                    found.append((path, node.module))
                found += [(path, a.name) for a in node.names if (node.module, a.name) in REMOVED_NAMES]
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name):
                if (node.value.id, node.attr) in REMOVED_NAMES:
                    found.append((path, f"{node.value.id}.{node.attr}"))
    assert found == []


def _mujoco_range(requirements):
    (req,) = [Requirement(r) for r in requirements if Requirement(r).name == "mujoco"]
    return req.specifier


def test_the_mujoco_range_is_the_same_in_pyproject_and_cmake():
    lo = re.search(r'set\(AUV_MUJOCO_MIN "([\d.]+)"\)', CMAKE).group(1)
    below = re.search(r'set\(AUV_MUJOCO_BELOW "([\d.]+)"\)', CMAKE).group(1)
    expected = SpecifierSet(f">={lo},<{below}")
    assert _mujoco_range(PYPROJECT["project"]["dependencies"]) == expected
    assert _mujoco_range(PYPROJECT["build-system"]["requires"]) == expected


@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs cmake")
def test_the_build_refuses_a_mujoco_outside_the_range(tmp_path):
    """CMake configure with a Python whose mujoco reports 4.1.0: one clear error."""
    version = "4.1.0"
    fake = tmp_path / "python"  # this interpreter, except that `import mujoco` reports `version`
    fake.write_text(
        "#!/bin/sh\n"
        f'case "$2" in *"import mujoco"*) echo {tmp_path}; echo {version}; exit 0;; esac\n'
        f'exec {sys.executable} "$@"\n'
    )
    fake.chmod(0o755)
    proc = subprocess.run(
        ["cmake", "-S", str(ROOT), "-B", str(tmp_path / "build"), f"-DPython_EXECUTABLE={fake}"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode != 0
    text = " ".join(proc.stderr.split())
    assert (
        f"mujoco {version} (at {tmp_path}) is outside the range the hydrodynamics plugin is written "
        'for: >=4.0.1,<4.1. Install a mujoco in that range (pip install "mujoco>=4.0.1,<4.1") and '
        "build again." in text
    )


def test_license_file_is_the_license_pyproject_names():
    assert PYPROJECT["project"]["license"] == "Apache-2.0"
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    assert "END OF TERMS AND CONDITIONS" in text


def test_classifiers_and_extras():
    classifiers = PYPROJECT["project"]["classifiers"]
    for v in ("3.11", "3.12"):
        assert f"Programming Language :: Python :: {v}" in classifiers
    assert not any(c.startswith("License ::") for c in classifiers)  # PEP 639: the expression says it
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert [Requirement(r).name for r in extras["gym"]] == ["gymnasium"]
    assert "gymnasium" in [Requirement(r).name for r in extras["test"]]


def test_this_interpreter_is_admitted():
    assert f"{sys.version_info.major}.{sys.version_info.minor}" in SpecifierSet(
        PYPROJECT["project"]["requires-python"]
    )
