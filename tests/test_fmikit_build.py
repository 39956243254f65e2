"""Fast tests of the vendoring builder: import rewriting, checks, specs, clear errors.

Reference: docs/develop.md (only `from pkg.x import y` is allowed between packages).
"""

import pytest

from fmikit_toys.specs import CLASH_A, CLASH_B, TOYLAG
from mavigc.fmi import build
from mavigc.fmi.build import FmuSpec, build_fmu, check_vendored_imports, rewrite_imports
from mavigc.fmi.errors import FmuBuildError, InputError, VendoringError
from mavigc.mission.buildcli import SPECS, add_arguments_build, build_all


def test_rewrite_imports_only_touches_project_from_imports():
    text = ("from mavigc.components.plant.state import S\n"
            "    from mavigc.fmi.base import MavFmuBase  # lazy\n"
            "from mavigc.components.plant import dynamics\n"
            "from mavigcx.y import z\n"
            "import numpy as np\n"
            "from toy.a import b\n")
    out = rewrite_imports(text, ["mavigc.components.plant", "mavigc.fmi"], "mavigc_v_00000000")
    assert out.splitlines() == [
        "from mavigc_v_00000000.mavigc.components.plant.state import S",
        "    from mavigc_v_00000000.mavigc.fmi.base import MavFmuBase  # lazy",
        "from mavigc_v_00000000.mavigc.components.plant import dynamics",
        "from mavigcx.y import z",
        "import numpy as np",
        "from toy.a import b",  # not vendored here: left for the check to report
    ]


@pytest.mark.parametrize("line, what", [
    ("import mavigc.components.plant.state\n", "bare import of 'mavigc.components.plant.state'"),
    ("import mavigc.fmi.base as fb\n", "bare import of 'mavigc.fmi.base'"),
    ("from mavigc.components.supervisor.algorithm import step\n",
     "bare import of 'mavigc.components.supervisor.algorithm'"),
    ("x = importlib.resources.files('mavigc.components.plant')\n",
     "literal 'mavigc.components.plant'"),
    ("from ... import far\n", "relative import escapes"),
])
def test_check_vendored_imports_reports_file_line_and_form(tmp_path, line, what):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "mod.py").write_text("import math\n" + line)
    with pytest.raises(VendoringError, match="pkg/mod.py:2") as info:
        check_vendored_imports(tmp_path, "mavigc_v_00000000")
    assert what in str(info.value)


def test_check_vendored_imports_accepts_rewritten_tree(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "mod.py").write_text(
        "from mavigc_v_00000000.mavigc.components.plant.state import S\n"
        "from . import sibling\n")
    check_vendored_imports(tmp_path, "mavigc_v_00000000")


def test_build_refuses_a_bare_project_import(tmp_path):
    (tmp_path / "badpkg").mkdir()
    (tmp_path / "badpkg" / "__init__.py").write_text("")
    (tmp_path / "badpkg" / "fmu.py").write_text("import mavigc.fmi.base as base\n")
    spec = FmuSpec("Bad", "badpkg.fmu:BadSlave", ("badpkg", "mavigc.fmi"),
                   source_roots=(tmp_path, build.SRC))
    with pytest.raises(VendoringError,
                       match="badpkg/fmu.py:1: bare import of 'mavigc.fmi.base'"):
        build_fmu(spec, tmp_path / "out")


def test_missing_module_or_class_is_named(tmp_path):
    spec = FmuSpec("Nope", "toylag.nothere:ToyLagSlave", TOYLAG.packages,
                   source_roots=TOYLAG.source_roots)
    with pytest.raises(FmuBuildError, match="module 'toylag.nothere' .* does not exist"):
        build_fmu(spec, tmp_path)
    spec = FmuSpec("Nope", "toylag.fmu:Missing", TOYLAG.packages,
                   source_roots=TOYLAG.source_roots)
    with pytest.raises(FmuBuildError, match="module 'toylag.fmu' has no class 'Missing'"):
        build_fmu(spec, tmp_path)
    assert not list(tmp_path.iterdir())


def test_spec_checks():
    with pytest.raises(FmuBuildError, match="package.module:Class"):
        FmuSpec("X", "plant.fmu", ("plant",))
    with pytest.raises(FmuBuildError, match="not in packages"):
        FmuSpec("X", "mavigc.components.plant.fmu:S", ("mavigc.fmi",))
    with pytest.raises(FmuBuildError, match="not found"):
        build._collect(FmuSpec("X", "ghost.fmu:S", ("ghost",)))


def test_vendor_name_changes_with_content_and_differs_per_fmu(tmp_path):
    import dataclasses
    import shutil

    names = {build.vendor_name(s, build._digest(s, build._collect(s)))
             for s in (TOYLAG, CLASH_A, CLASH_B)}
    assert len(names) == 3 and all(n.startswith("mavigc_") for n in names)
    files = build._collect(TOYLAG)
    assert "toylag/data/lag.toml" in files and "mavigc/fmi/base.py" in files
    assert build._digest(TOYLAG, files) == build._digest(TOYLAG, build._collect(TOYLAG))
    # one changed byte in one vendored file changes the digest (same spec name)
    toys = TOYLAG.source_roots[0]
    shutil.copytree(toys / "toylag", tmp_path / "toylag")
    edited = dataclasses.replace(TOYLAG, source_roots=(tmp_path, *TOYLAG.source_roots[1:]))
    assert build._digest(edited, build._collect(edited)) == build._digest(TOYLAG, files)
    lag = tmp_path / "toylag" / "data" / "lag.toml"
    lag.write_text(lag.read_text() + " ")
    assert build._digest(edited, build._collect(edited)) != build._digest(TOYLAG, files)


def test_registry_and_cli_arguments():
    import argparse

    from mavigc.registry import components

    assert set(SPECS) == {u.model_name for u in components().values()} >= {
        "MavPlant", "IgcController", "WaypointSupervisor", "MavEnvironment", "MavSensors",
        "BaselineController"}
    c = "mavigc.components."
    assert SPECS["IgcController"].packages == (c + "igc", c + "plant", "mavigc.fmi")
    assert SPECS["MavSensors"].packages == (c + "sensors", c + "environment", c + "plant",
                                            "mavigc.fmi")
    parser = argparse.ArgumentParser()
    add_arguments_build(parser)
    args = parser.parse_args(["--only", "MavPlant", "WaypointSupervisor"])
    assert (args.out, args.only) == ("fmus", ["MavPlant", "WaypointSupervisor"])
    with pytest.raises(InputError, match="Ghost"):
        build_all("unused", ["Ghost"])


def _tree(root, files):
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_import_closure_follows_only_what_is_imported(tmp_path):
    """By AST: absolute, relative, `from pkg import submodule`, imports inside functions;
    parent packages included; modules nobody imports left out; others are external."""
    from mavigc.fmi.build import import_closure, tree_locator

    _tree(tmp_path, {
        "app/__init__.py": "",
        "app/main.py": ("import math\nimport numpy as np\nfrom app.core import f\n"
                        "from app import helpers\nfrom . import rel\n"
                        "def g():\n    from app.lazy.deep import h\n"),
        "app/core.py": "from mavigc.fmi.errors import InputError\nX = 1\n",
        "app/helpers.py": "",
        "app/rel.py": "from .core import X\n",
        "app/lazy/__init__.py": "",
        "app/lazy/deep.py": "",
        "app/unused.py": "import scipy\n",
    })
    closure = import_closure(["app.main"], tree_locator([tmp_path, build.SRC]),
                             {"app", "mavigc"}.__contains__)
    assert set(closure.modules) == {"app", "app.main", "app.core", "app.helpers", "app.rel",
                                    "app.lazy", "app.lazy.deep", "mavigc", "mavigc.fmi",
                                    "mavigc.fmi.errors"}
    assert closure.modules["app.lazy"] == "app/lazy/__init__.py"
    assert closure.external == {"math", "numpy"}  # mavigc/fmi/errors.py imports nothing
    assert closure.missing == {}
    assert closure.importers["app.lazy.deep"] == "app/main.py:7"


def test_collect_ships_the_closure_and_names_what_cannot_ship(tmp_path):
    _tree(tmp_path, {
        "toy/__init__.py": "",
        "toy/fmu.py": "from toy.model import f\nfrom mavigc.fmi.base import MavFmuBase\n",
        "toy/model.py": "",
        "toy/cli.py": "import argparse\n",
        "toy/data/x.toml": "a = 1\n",
    })
    spec = FmuSpec("Toy", "toy.fmu:S", ("toy", "mavigc.fmi"), data=("toy/data/*.toml",),
                   exclude=("*/cli.py",), source_roots=(tmp_path, build.SRC))
    assert list(build._collect(spec)) == [
        "mavigc/__init__.py", "mavigc/fmi/__init__.py", "mavigc/fmi/base.py",
        "mavigc/fmi/component.py", "mavigc/fmi/errors.py", "toy/__init__.py",
        "toy/data/x.toml", "toy/fmu.py", "toy/model.py"]
    (tmp_path / "toy/model.py").write_text("from mavigc.components.plant.state import S\n"
                                           "from toy.ghost import g\n")
    with pytest.raises(FmuBuildError) as info:
        build._collect(spec)
    assert "toy/model.py:2: imports 'toy.ghost', which does not exist" in str(info.value)
    assert ("toy/model.py:1: imports 'mavigc.components.plant.state', but package "
            "'mavigc.components.plant' is not in the spec's packages") in str(info.value)
    (tmp_path / "toy/model.py").write_text("from toy import cli\n")
    with pytest.raises(FmuBuildError, match=r"excludes as host-only:\n  toy/cli.py "
                                            r"\(imported at toy/model.py:1\)"):
        build._collect(spec)


def test_project_metadata_comes_from_pyproject_and_license():
    import tomllib

    meta = build.project_metadata()
    project = tomllib.loads((build.SRC.parent / "pyproject.toml").read_text())["project"]
    assert (meta.name, meta.version, meta.license) == (project["name"], project["version"],
                                                       project["license"])
    assert meta.python == (3, 11)  # requires-python; tomllib is used at run time
    assert meta.author == "the mav-igc developers"
    assert meta.copyright.startswith("Copyright (c) 2026")
    assert meta.generation_tool.startswith(f"mav-igc {project['version']} (mavigc.fmi.build) with "
                                           "pythonfmu 0.7.0")
    assert "CPython >= 3.11 with numpy" in meta.host_requirements(["numpy"])
