"""Build one FMU with the project code it needs vendored under a unique name.

What ships is chosen by need: the import closure of the slave module (`import_closure`,
by AST over `import`/`from ... import` statements, following only project packages),
plus the declared data files, never whole packages by glob.

pythonfmu runs every FMU of a process in one interpreter with one `sys.modules`: two
FMUs that ship a `plant/` package (or two builds of one FMU) silently share the first
one's modules. `build_fmu` therefore copies those modules into a fresh package
`mavigc_<name>_<digest>` (digest: 8 hex of SHA-256 over the spec and every vendored
file), rewrites our absolute imports `from plant.x import y` to
`from mavigc_<name>_<digest>.plant.x import y`, writes a generated pythonfmu script
`<vendor>_slave.py` (unique module stem, listed in `resources/slavemodule.txt`) whose
single class, named after the FMU, subclasses the vendored slave class, builds with
`pythonfmu.builder.FmuBuilder.build_FMU` and finally requires
`fmpy.validation.validate_fmu` to return no problems.

How pythonfmu 0.7.0 finds the class (libpythonfmu-export `findClass`, checked against
its source and by the tests): it imports the module named in `slavemodule.txt` (a
`sys.modules` hit if that name is already loaded!), re-executes the script text into a
fresh namespace and takes the class whose `__mro__` has `Fmi2Slave` deepest. The
generated subclass is always the deepest, and the unique stem makes the import hit
only this build's script. findClass also releases the module's dict once too often
per instantiation; the generated script pins it (see `_SCRIPT`).
"""

from __future__ import annotations

import ast
import hashlib
import html
import logging
import re
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from mavigc.fmi.errors import FmuBuildError, VendoringError

__all__ = [
    "PROJECT_PACKAGES",
    "SRC",
    "FmuSpec",
    "ImportClosure",
    "ProjectMetadata",
    "build_fmu",
    "check_vendored_imports",
    "STEP_AND_SET_RULES_HTML",
    "documentation_model_html",
    "import_closure",
    "project_metadata",
    "rewrite_imports",
    "tree_locator",
    "vendor_name",
]

log = logging.getLogger(__name__)

SRC = Path(__file__).resolve().parents[2]
"""The `src/` folder of this checkout, the default source root [path]."""

PROJECT_PACKAGES = frozenset({"mavigc"})
"""The top-level package of mav-igc; never imported bare from inside an FMU."""


def within(module: str, packages: Iterable[str]) -> bool:
    """Whether the dotted `module` is one of `packages` or inside one."""
    return any(module == p or module.startswith(p + ".") for p in packages)


def _tops(packages: Iterable[str]) -> set[str]:
    return {p.split(".")[0] for p in packages}


# Calls that look a package up by name: a literal project name there escapes vendoring.
_NAME_LOOKUPS = {"files", "import_module", "__import__", "find_spec", "as_file"}


@dataclass(frozen=True)
class FmuSpec:
    """What to build.

    Attributes:
        name: FMU name and modelIdentifier, e.g. "MavPlant" (a Python identifier).
        slave: "package.module:ClassName" of the slave class in the source tree.
        packages: (dotted) packages the FMU may vendor (the slave's package,
            "mavigc.fmi", ...). What ships of them is the import closure of the slave
            module (and of `modules` and the `native` hooks); a project package the
            closure reaches that is not listed here fails the build.
        modules: extra modules to vendor with their closure, for code loaded by a
            name the AST cannot see (importlib with a computed name); normally empty.
        data: glob patterns relative to a source root for data files, e.g.
            "mavigc/components/plant/data/*.toml"; copied to the same place inside the
            vendored tree, so
            `Path(__file__).parent / "data"` keeps working.
        exclude: glob patterns of files that must never ship (host-only tools such as
            "*/plant/calibrate.py"); a closure that needs one fails the build, naming the import.
        source_roots: folders searched, in order, for `packages` and `data`.
        options: pythonfmu model options passed to `build_FMU` (they override the
            CoSimulation flags the base class derives; normally leave empty).
        requirements: the third-party packages the FMU's code imports at run time,
            written to `resources/requirements.txt` (the file `pythonfmu deploy` reads),
            so what the embedding interpreter needs is machine-readable.
        native: (folder, "module:function") pairs: compiled parts built at build time
            for this platform. `function(dest)` (imported from the vendored copy, i.e.
            the sources that go into the FMU) writes into `folder` (relative to the
            vendor root, e.g. "mavigc/components/plant/_native"). A failure (no C compiler,
            say) is a
            warning: the FMU still works, slower, on the pure-Python path it falls
            back to.
    """

    name: str
    slave: str
    packages: tuple[str, ...]
    modules: tuple[str, ...] = ()
    data: tuple[str, ...] = ()
    exclude: tuple[str, ...] = ()
    source_roots: tuple[Path, ...] = (SRC,)
    options: Mapping[str, Any] = field(default_factory=dict, hash=False)
    requirements: tuple[str, ...] = ("numpy",)
    native: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):
        if not self.name.isidentifier():
            raise FmuBuildError(f"FMU name {self.name!r} must be a Python identifier")
        module, sep, cls = self.slave.partition(":")
        if not (sep and module and cls.isidentifier()):
            raise FmuBuildError(f"FMU {self.name}: slave {self.slave!r} must be "
                                "'package.module:Class'")
        if not within(module, self.packages):
            raise FmuBuildError(f"FMU {self.name}: slave package of {self.slave!r} is not in "
                                f"packages {list(self.packages)}")
        object.__setattr__(self, "packages", tuple(self.packages))
        object.__setattr__(self, "modules", tuple(self.modules))
        for mod in self.modules:
            if not within(mod, self.packages):
                raise FmuBuildError(f"FMU {self.name}: module {mod!r} is not in packages "
                                    f"{list(self.packages)}")
        object.__setattr__(self, "data", tuple(self.data))
        object.__setattr__(self, "exclude", tuple(self.exclude))
        object.__setattr__(self, "requirements", tuple(self.requirements))
        object.__setattr__(self, "native", tuple((str(f), str(h)) for f, h in self.native))
        for folder, hook in self.native:
            if not within(folder.replace("/", "."), self.packages) or ":" not in hook:
                raise FmuBuildError(f"FMU {self.name}: native part ({folder!r}, {hook!r}) "
                                    "must be (folder in a vendored package, 'module:function')")
        object.__setattr__(self, "source_roots", tuple(Path(p) for p in self.source_roots))


@dataclass(frozen=True)
class ProjectMetadata:
    """What every FMU declares about its origin and its host (modelDescription attributes,
    documentation/index.html, the run-time Python check of the generated script).

    Attributes:
        name, version: the distribution (pyproject.toml [project] name/version).
        author, copyright: from the LICENSE's "Copyright (c) <year> <holder>" line.
        license: SPDX expression (pyproject.toml [project] license).
        python: the minimum CPython (major, minor) a host must embed, from
            requires-python (">=3.11": tomllib, which the components use at run time).
        license_text: the LICENSE file, shipped as documentation/licenses/license.txt.
    """

    name: str
    version: str
    author: str
    copyright: str
    license: str
    python: tuple[int, int]
    license_text: str

    @property
    def generation_tool(self) -> str:
        import pythonfmu

        return (f"{self.name} {self.version} (mavigc.fmi.build) with pythonfmu "
                f"{pythonfmu.__version__}")

    def host_requirements(self, requirements: Iterable[str]) -> str:
        """One sentence for the model description: what the host process must provide."""
        py = ".".join(map(str, self.python))
        extra = " with " + ", ".join(requirements) if requirements else ""
        return (f"Runs inside the host process: needs CPython >= {py}{extra} there "
                "(pythonfmu 0.7.0; see documentation/index.html)")


def project_metadata(repo: Path | None = None) -> ProjectMetadata:
    """Metadata of this checkout: pyproject.toml and LICENSE in `repo` (default: the
    folder above SRC); an installed distribution's metadata if there is no pyproject.

    Raises:
        FmuBuildError: neither is found, or requires-python is not of the form ">=X.Y".
    """
    import tomllib

    repo = Path(repo) if repo is not None else SRC.parent
    pyproject, license_file = repo / "pyproject.toml", repo / "LICENSE"
    if pyproject.is_file():
        project = tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]
        name, version = project["name"], project["version"]
        spdx, requires = project.get("license", ""), project.get("requires-python", "")
        text = license_file.read_text(encoding="utf-8") if license_file.is_file() else ""
    else:
        from importlib import metadata

        try:
            dist = metadata.distribution("mav-igc")
        except metadata.PackageNotFoundError:
            raise FmuBuildError(f"no {pyproject} and no installed mav-igc: cannot tell the "
                                "FMUs' version") from None
        name, version = dist.metadata["Name"], dist.version
        spdx = dist.metadata.get("License-Expression") or dist.metadata.get("License") or ""
        requires = dist.metadata.get("Requires-Python") or ""
        text = next((f.read_text() for f in dist.files or () if f.name == "LICENSE"), "")
    found = re.fullmatch(r"\s*>=\s*(\d+)\.(\d+)\s*", requires)
    if not found:
        raise FmuBuildError(f"requires-python {requires!r} of {name} is not '>=X.Y'")
    line = next((ln.strip() for ln in text.splitlines() if ln.strip().startswith("Copyright")),
                f"Copyright the {name} developers")
    holder = re.sub(r"^Copyright\s*(\(c\)|©)?\s*(\d{4}(-\d{4})?)?\s*", "", line) or name
    return ProjectMetadata(name=name, version=version, author=holder, copyright=line,
                           license=spdx or "see documentation/licenses/license.txt",
                           python=(int(found[1]), int(found[2])), license_text=text)


def vendor_name(spec: FmuSpec, digest: str) -> str:
    """The vendored package name for `spec` and an 8-hex digest."""
    return f"mavigc_{spec.name.lower()}_{digest}"


def _find_package(spec: FmuSpec, package: str) -> Path:
    rel = package.replace(".", "/")
    for root in spec.source_roots:
        if (root / rel / "__init__.py").is_file():
            return root / rel
    raise FmuBuildError(f"FMU {spec.name}: package {package!r} not found (no {rel}/__init__.py "
                        f"under {[str(r) for r in spec.source_roots]})")


@dataclass(frozen=True)
class ImportClosure:
    """What a set of root modules imports, transitively (see `import_closure`).

    Attributes:
        modules: module name -> its file key (as returned by the locator), for every
            followed module reached, parent packages included.
        external: top-level names imported but not followed (stdlib, numpy, ...).
        missing: followed module that must exist but was not found -> "file:line"
            of the first import of it.
        importers: followed module -> "file:line" of its first import (roots: "").
    """

    modules: Mapping[str, str]
    external: frozenset[str]
    missing: Mapping[str, str]
    importers: Mapping[str, str]


Locator = Callable[[str], "tuple[str, str, bool] | None"]
"""module name -> (file key, source text, is a package) or None if there is no such module."""


def import_closure(roots: Iterable[str], locate: Locator,
                   follow: Callable[[str], bool]) -> ImportClosure:
    """The modules `roots` import, transitively, by AST (nothing is executed).

    Every `import a.b` and `from a.b import c` statement counts, also inside functions
    and `try`/`if` blocks (conservative), and relative imports are resolved. A module
    whose top-level name satisfies `follow` is located and parsed in turn; any other
    top-level name lands in `external`. For `from a.b import c`, `a.b` must exist and
    `a.b.c` is followed if it is a module (else `c` is a name defined in `a.b`).
    Parent packages of every module reached are part of the closure.
    """
    todo: list[tuple[str, bool, str]] = [(m, True, "") for m in roots]
    modules: dict[str, str] = {}
    importers: dict[str, str] = {}
    missing: dict[str, str] = {}
    external: set[str] = set()
    absent: set[str] = set()
    while todo:
        mod, required, where = todo.pop()
        top = mod.split(".")[0]
        if not follow(top):
            external.add(top)
            continue
        if mod in modules or mod in absent:
            if mod in absent and required:
                missing.setdefault(mod, where)
            continue
        found = locate(mod)
        if found is None:
            absent.add(mod)
            if required:
                missing.setdefault(mod, where)
            continue
        key, text, is_package = found
        modules[mod] = key
        importers.setdefault(mod, where)
        parts = mod.split(".")
        todo += [(".".join(parts[:i]), True, key) for i in range(1, len(parts))]
        package = parts if is_package else parts[:-1]
        for node in ast.walk(ast.parse(text, filename=key)):
            at = f"{key}:{getattr(node, 'lineno', 0)}"
            if isinstance(node, ast.Import):
                todo += [(a.name, True, at) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package[: len(package) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if not target:
                    continue
                todo.append((target, True, at))
                todo += [(f"{target}.{a.name}", False, at) for a in node.names if a.name != "*"]
    return ImportClosure(modules, frozenset(external), missing, importers)


def tree_locator(roots: Iterable[Path]) -> Locator:
    """Locator over source folders: `a.b` is `<root>/a/b.py` or `<root>/a/b/__init__.py`
    in the first root that has it; file keys are posix paths relative to that root."""
    roots = [Path(r) for r in roots]

    def locate(mod: str):
        base = mod.replace(".", "/")
        for root in roots:
            for rel, is_package in ((f"{base}.py", False), (f"{base}/__init__.py", True)):
                path = root / rel
                if path.is_file():
                    return rel, path.read_text(encoding="utf-8"), is_package
        return None
    return locate


def _roots(spec: FmuSpec) -> list[str]:
    """Closure roots: the slave module, the native build hooks, the extra modules."""
    return ([spec.slave.partition(":")[0]] + [hook.partition(":")[0] for _, hook in spec.native]
            + list(spec.modules))


def _collect(spec: FmuSpec) -> dict[str, Path]:
    """Relative path (posix, from the vendor root) -> source file, sorted.

    The import closure of `_roots(spec)` over the spec's packages, plus the `data` files.
    """
    for package in spec.packages:
        _find_package(spec, package)
    wanted = _tops(spec.packages) | PROJECT_PACKAGES
    closure = import_closure(_roots(spec), tree_locator(spec.source_roots), wanted.__contains__)
    parents = {".".join(p.split(".")[:i]) for p in spec.packages
               for i in range(1, p.count(".") + 1)}
    module = spec.slave.partition(":")[0]
    if module in closure.missing:
        raise FmuBuildError(f"FMU {spec.name}: module {module!r} of slave {spec.slave!r} "
                            f"does not exist (yet)")
    problems = [f"{where}: imports {mod!r}, which does not exist"
                for mod, where in sorted(closure.missing.items())]
    problems += [f"{closure.importers[mod]}: imports {mod!r}, but package "
                 f"{mod.rpartition('.')[0] or mod!r} is not in the spec's packages "
                 f"{list(spec.packages)}"
                 for mod in sorted(closure.modules)
                 if not within(mod, spec.packages) and mod not in parents]
    if problems:
        raise FmuBuildError(f"FMU {spec.name}: the code to vendor cannot be collected:\n  "
                            + "\n  ".join(problems))
    files: dict[str, Path] = {}
    by_key = {key: mod for mod, key in closure.modules.items()}
    for key in by_key:
        root = next(r for r in spec.source_roots if (r / key).is_file())
        files[key] = root / key
    for pattern in spec.data:
        if not within(pattern.rpartition("/")[0].replace("/", "."), spec.packages):
            raise FmuBuildError(f"FMU {spec.name}: data pattern {pattern!r} is outside the "
                                f"vendored packages {list(spec.packages)}")
        matches = [p for root in spec.source_roots for p in sorted(root.glob(pattern))
                   if p.is_file() and "__pycache__" not in p.parts]
        if not matches:
            log.warning("FMU %s: data pattern %r matches no file", spec.name, pattern)
        for src in matches:
            root = next(r for r in spec.source_roots if src.is_relative_to(r))
            files.setdefault(src.relative_to(root).as_posix(), src)
    excluded = sorted(rel for rel in files
                      if any(PurePosixPath(rel).match(pattern) for pattern in spec.exclude))
    if excluded:
        raise FmuBuildError(
            f"FMU {spec.name}: needs file(s) the spec excludes as host-only:\n  " + "\n  ".join(
                f"{rel} (imported at {closure.importers.get(by_key.get(rel, ''), '?')})"
                if rel in by_key else f"{rel} (a data file)" for rel in excluded))
    return dict(sorted(files.items()))


def _digest(spec: FmuSpec, files: Mapping[str, Path]) -> str:
    h = hashlib.sha256(f"{spec.name}\0{spec.slave}\0".encode())
    for rel, src in files.items():
        h.update(rel.encode() + b"\0" + src.read_bytes() + b"\0")
    return h.hexdigest()[:8]


def rewrite_imports(text: str, packages: Iterable[str], vendor: str) -> str:
    """Rewrite `from <pkg>[.mod] import ...` lines (any indentation) to `from <vendor>.<pkg>...`.

    Only this form is rewritten (the developer page allows no other); anything else that
    names a project package is caught by `check_vendored_imports`.
    """
    names = "|".join(re.escape(p) for p in sorted(_tops(packages)))
    pattern = re.compile(rf"^(\s*from\s+)((?:{names})(?:\.[\w.]+)?\s+import\b)", re.MULTILINE)
    return pattern.sub(rf"\g<1>{vendor}.\g<2>", text)


def check_vendored_imports(root: Path, vendor: str,
                           bare: Iterable[str] = PROJECT_PACKAGES) -> None:
    """Raise VendoringError if a .py file under `root` imports a bare project package.

    Catches `import plant`, `import plant.x as y`, `from plant import x` left
    unrewritten, relative imports that escape the vendored tree, and packages looked
    up by a literal name (`importlib.resources.files("plant")`, `import_module(...)`),
    which inside an FMU would load the host's copy, or nothing, instead of the vendored one.
    """
    bare = set(bare)
    problems = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        depth = len(path.relative_to(root).parts) - 1  # package levels above the file
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    if node.level > depth:
                        problems.append(f"{path.relative_to(root)}:{node.lineno}: relative "
                                        f"import escapes package {vendor}")
                    continue
                mods = [node.module or ""]
            elif (isinstance(node, ast.Call) and node.args
                  and isinstance(node.args[0], ast.Constant)
                  and isinstance(node.args[0].value, str)
                  and getattr(node.func, "attr", getattr(node.func, "id", None))
                  in _NAME_LOOKUPS):
                name = node.args[0].value
                if name.split(".")[0] in bare:
                    problems.append(f"{path.relative_to(root)}:{node.lineno}: package looked up "
                                    f"by the literal {name!r} (use __package__)")
                continue
            else:
                continue
            for mod in mods:
                if mod.split(".")[0] in bare:
                    problems.append(f"{path.relative_to(root)}:{node.lineno}: bare import of "
                                    f"{mod!r} (use 'from {mod} import ...' and vendor it)")
    if problems:
        raise VendoringError(f"vendored package {vendor} imports project packages directly:\n  "
                             + "\n  ".join(problems))


_SCRIPT = '''"""Generated by mavigc.fmi.build for FMU {name}: do not edit.

Vendored package: {vendor} (from {packages}); slave class: {slave}.
"""

import os as _os
import sys as _sys

_NEEDS = {python!r}  # CPython (major, minor) this FMU's code needs: requires-python


class _Unsupported:
    """Stand-in slave on a Python older than _NEEDS: the vendored code is not even
    imported (it would fail with a bare ImportError, whose text pythonfmu 0.7.0 does not
    pass on). Instantiation succeeds, the reason is logged, and every later call fails
    with it (fmi2Fatal; fmi2DoStep: fmi2Discard), so a host with logging on sees one line."""

    _pins = []

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._why = ("FMU {name} needs CPython >= %d.%d in the host process; this host "
                     "embeds Python %s (%s). Use a host whose interpreter is CPython >= %d.%d "
                     "with numpy (documentation/index.html)"
                     % (_NEEDS + (_sys.version.split()[0], _sys.executable) + _NEEDS))
        self.log(self._why, _Status.error, "logStatusError")

    def _refuse(self, *args, **kwargs):
        # pythonfmu releases the instance, its class and its log queue on an exception
        # but keeps using them: keep them alive (see mavigc.fmi.base)
        self._pins.extend((self, type(self), self.log_queue) * 2)
        raise RuntimeError(self._why)

    setup_experiment = enter_initialization_mode = exit_initialization_mode = _refuse
    terminate = get_real = get_integer = get_boolean = get_string = _refuse
    set_real = set_integer = set_boolean = set_string = _refuse
    _get_fmu_state = _set_fmu_state = _refuse

    def do_step(self, current_time, step_size):
        self.log(self._why, _Status.error, "logStatusError")
        return False


if _sys.version_info[:2] < _NEEDS:
    from pythonfmu import Fmi2Slave as _Base
    from pythonfmu.enums import Fmi2Status as _Status

    class _Slave(_Unsupported, _Base):
        pass
else:
    # A host may delete the folder this FMU was first extracted to and extract it again
    # (fmpy.simulate_fmu does, per run). pythonfmu then finds this module and the vendored
    # package in sys.modules, pointing at the deleted folder. Drop them, so the import
    # below loads the current extraction (the wrapper has just put its resources/ first on
    # sys.path).
    _pkg = _sys.modules.get("{vendor}")
    if _pkg is not None and not _os.path.isdir(list(_pkg.__path__)[0]):
        for _key in [k for k in _sys.modules if k == "{vendor}" or k.startswith("{vendor}.")]:
            del _sys.modules[_key]

    from {vendor}.{module} import {cls} as _Slave  # noqa: E402

# pythonfmu 0.7.0's findClass re-executes this file with globals() = this module's
# dict and then Py_DECREFs that borrowed dict once per fmi2Instantiate. Without an
# extra reference the dict is freed after the first instance and the next
# instantiate fails ("module has no attribute '{name}'") or reads freed memory. Each
# execution (import and every re-execution) pins one reference; no assignment is
# made because re-execution writes names into a throwaway locals dict.
globals().setdefault("_fmikit_pins", []).append(globals())


class {name}(_Slave):
    """FMU {name}: {cls} from {vendor}.{module}."""

    author = {author!r}
    version = {version!r}
    license = {license!r}
    copyright = {copyright!r}
    generation_tool = {generation_tool!r}
    host_requirements = {host_requirements!r}


# On re-execution by findClass the class above lands in a throwaway locals dict, but
# the wrapper then reads `{name}` from the module: rebind it to the fresh class.
globals()["{name}"] = {name}
'''


def _stage(spec: FmuSpec, files: Mapping[str, Path], stage: Path, vendor: str,
           meta: ProjectMetadata) -> Path:
    """Write the vendored tree and the generated script into `stage`; return the script."""
    root = stage / vendor
    root.mkdir()
    (root / "__init__.py").write_text(f'"""Vendored sources of FMU {spec.name}."""\n')
    for rel, src in files.items():
        dst = root / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if dst.suffix == ".py":
            dst.write_text(rewrite_imports(src.read_text(encoding="utf-8"),
                                           spec.packages, vendor), encoding="utf-8")
        else:
            shutil.copy2(src, dst)
    check_vendored_imports(root, vendor)
    module, _, cls = spec.slave.partition(":")
    script = stage / f"{vendor}_slave.py"
    script.write_text(_SCRIPT.format(
        name=spec.name, vendor=vendor, packages=list(spec.packages), slave=spec.slave,
        module=module, cls=cls, python=meta.python, author=meta.author,
        version=meta.version, license=meta.license, copyright=meta.copyright,
        generation_tool=meta.generation_tool,
        host_requirements=meta.host_requirements(spec.requirements)))
    return script


def _build_native(spec: FmuSpec, root: Path, vendor: str) -> None:
    """Run the spec's native build hooks into the staged vendor tree (warn on failure).

    The hook is imported from the *vendored* copy (`<vendor>.<module>`), so it compiles
    the sources that go into the FMU, not whatever the build process imported."""
    import importlib

    for folder, hook in spec.native:
        module, _, fn = hook.partition(":")
        try:
            path = getattr(importlib.import_module(f"{vendor}.{module}"), fn)(root / folder)
        except Exception as exc:  # the FMU falls back to its Python path
            log.warning("FMU %s: native part %s not built (%s); the FMU will use its "
                        "pure-Python path", spec.name, hook, exc)
            continue
        log.info("FMU %s: native part %s", spec.name, Path(path).name)


def _check_slave(spec: FmuSpec, vendor: str) -> None:
    """Import the vendored slave class; raise FmuBuildError naming what is missing."""
    import importlib

    from pythonfmu import Fmi2Slave

    module, _, cls = spec.slave.partition(":")
    try:
        mod = importlib.import_module(f"{vendor}.{module}")
    except ModuleNotFoundError as exc:
        if exc.name and f"{vendor}.{module}".startswith(exc.name):
            raise FmuBuildError(f"FMU {spec.name}: module {module!r} of slave {spec.slave!r} "
                                f"does not exist (yet)") from exc
        raise FmuBuildError(f"FMU {spec.name}: importing {module!r} failed: "
                            f"{_unvendor(exc, vendor)}") from exc
    except Exception as exc:
        raise FmuBuildError(f"FMU {spec.name}: importing {module!r} failed: "
                            f"{_unvendor(exc, vendor)}") from exc
    klass = getattr(mod, cls, None)
    if klass is None:
        raise FmuBuildError(f"FMU {spec.name}: module {module!r} has no class {cls!r} (yet)")
    if not (isinstance(klass, type) and issubclass(klass, Fmi2Slave)):
        raise FmuBuildError(f"FMU {spec.name}: {spec.slave} is not an Fmi2Slave subclass")


def _unvendor(exc: BaseException, vendor: str) -> str:
    """`Type: message` of exc with the vendor prefix removed, for readable errors."""
    return f"{type(exc).__name__}: {exc}".replace(vendor + ".", "")


def _forget(stage: Path, vendor: str, stem: str) -> None:
    """Undo what building did to this process: sys.path entry and imported modules."""
    while str(stage) in sys.path:
        sys.path.remove(str(stage))
    for key in [k for k in sys.modules
                if k in (vendor, stem) or k.startswith(vendor + ".")]:
        del sys.modules[key]


def _add_bytecode(fmu: Path) -> None:
    """Add hash-checked bytecode of every Python file under resources/ to the FMU.

    A host extracts an FMU into a fresh folder per instantiation, so Python would compile
    every vendored module again each time (about 40 ms of a 0.1 s start, measured). The
    `__pycache__/<name>.<cache tag>.pyc` files are CHECKED_HASH pycs: valid only while the
    source's hash matches (zip extraction does not keep mtimes) and only for the same
    Python version (others ignore them and compile as before).
    """
    import py_compile
    import zipfile

    tag = sys.implementation.cache_tag
    if tag is None:
        return
    with tempfile.TemporaryDirectory(prefix="fmikit_pyc_") as tmp, \
            zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as z:
        names = set(z.namelist())
        for name in sorted(n for n in names if n.startswith("resources/") and n.endswith(".py")):
            pure = PurePosixPath(name)
            arc = str(pure.parent / "__pycache__" / f"{pure.stem}.{tag}.pyc")
            if arc in names:
                continue
            src = Path(tmp) / "m.py"
            src.write_bytes(z.read(name))
            out = py_compile.compile(
                str(src), cfile=str(Path(tmp) / "m.pyc"), dfile=name, doraise=True,
                optimize=0,  # the plain .pyc name: never assert-stripped code, even under -O
                invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
            z.write(out, arcname=arc)


STEP_AND_SET_RULES_HTML = """\
<li>fmi2DoStep: currentCommunicationPoint = where the last step ended (startTime at
first), communicationStepSize finite and &gt; 0, every Real input finite. With
canHandleVariableCommunicationStepSize = false: one constant step per run, a whole
number of DefaultExperiment stepSize.</li>
<li>fmi2Set*: parameters and inputs when instantiated or in initialization mode; after
initialization only inputs (and tunable parameters). Never outputs, calculated
parameters or constants.</li>
"""
"""The fmi2DoStep and fmi2Set* rules, as both builds enforce them (mavigc.fmi.base, the native
shell): two <li> of the "What a host may and may not do" list of documentation/index.html."""

_HOST_RULES = """\
<h2>What a host may and may not do</h2>
<p>The FMU enforces the FMI 2.0 co-simulation state machine and the causality and
variability rules. A refused call is logged (status fmi2Error, category logStatusError,
naming the call, the variable and the rule) and answered with the closest status
pythonfmu 0.7.0 can give: fmi2Discard for fmi2DoStep (nothing computed, state
unchanged), fmi2Fatal for every other call. Instantiate with loggingOn = fmi2True:
pythonfmu drops every message otherwise.</p>
<ul>
<li>Sequence: fmi2Instantiate, fmi2SetupExperiment (once), fmi2EnterInitializationMode,
fmi2ExitInitializationMode, fmi2DoStep ..., fmi2Terminate, fmi2FreeInstance
(fmi2Reset returns to Instantiated).</li>
""" + STEP_AND_SET_RULES_HTML + """\
<li>After fmi2Fatal call nothing more on the instance. Do not call anything after
fmi2FreeInstance: pythonfmu 0.7.0 cannot detect a freed instance (a crash).</li>
<li>The GUID passed to fmi2Instantiate is not checked: pythonfmu 0.7.0 does not pass it
to Python.</li>
</ul>
"""


def documentation_model_html(md: Any) -> str:
    """The end of an FMU's documentation/index.html, from its modelDescription (`md`, fmpy's
    read_model_description): "Defaults and capabilities" (DefaultExperiment, the
    CoSimulation flags) and the table of the variables. Shared by the pythonfmu and the
    native builds (fmi.native.build)."""
    e = html.escape
    ex = md.defaultExperiment
    cs = md.coSimulation
    rows = []
    for v in md.modelVariables:
        cells = [v.name, str(v.valueReference), v.causality, v.variability, v.type,
                 v.unit or "", v.displayUnit or "", "" if v.min is None else str(v.min),
                 "" if v.max is None else str(v.max), "" if v.start is None else str(v.start),
                 v.description or ""]
        rows.append("<tr>" + "".join(f"<td>{e(c)}</td>" for c in cells) + "</tr>")
    return f"""<h2>Defaults and capabilities</h2>
<p>DefaultExperiment: startTime {e(str(ex.startTime if ex else ""))} s, stopTime
{e(str(ex.stopTime if ex else ""))} s (a component-level default; a master sets the
mission's own duration), stepSize {e(str(ex.stepSize if ex else ""))} s.
canHandleVariableCommunicationStepSize = {str(cs.canHandleVariableCommunicationStepSize).lower()},
canGetAndSetFMUstate = {str(cs.canGetAndSetFMUstate).lower()},
canSerializeFMUstate = {str(cs.canSerializeFMUstate).lower()}.</p>
<h2>Variables</h2>
<table border="1">
<tr><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>type</th><th>unit</th>
<th>displayUnit</th><th>min</th><th>max</th><th>start</th><th>description</th></tr>
{chr(10).join(rows)}
</table>
"""


def _add_documentation(fmu: Path, spec: FmuSpec, meta: ProjectMetadata) -> None:
    """Add documentation/index.html (FMI 2.0's entry point) and the license to the FMU.

    The page is generated from the FMU's own modelDescription.xml: what the host needs
    (CPython version, packages, logging), the rules above, the variables and defaults.
    """
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    e = html.escape
    py = ".".join(map(str, meta.python))
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(md.modelName)}</title></head>
<body>
<h1>{e(md.modelName)} {e(meta.version)}</h1>
<p>{e(md.description or "")}</p>
<p>{e(meta.copyright)}. License: {e(meta.license)} (licenses/license.txt).
Generated by {e(meta.generation_tool)}.</p>
<h2>What the host needs</h2>
<ul>
<li><b>CPython &gt;= {py} in the host process</b> (the FMU's Python code runs in the
host's interpreter; on an older Python instantiation succeeds and every later call fails
with a message saying so), with {e(", ".join(spec.requirements) or "no third-party packages")}
installed (resources/requirements.txt). pythonfmu and this project need not be installed:
both ship inside the FMU.</li>
<li>Linux, non-Python hosts: LD_PRELOAD the interpreter's libpython3.X.so and set
PYTHONHOME/PYTHONPATH so it finds its standard library and numpy. Windows: python3.dll
on PATH. No macOS binary.</li>
<li>End a host process with _exit/os._exit after freeing the instances (pythonfmu
0.7.0's exit-time finalizer can abort the process).</li>
</ul>
{_HOST_RULES}
{documentation_model_html(md)}</body></html>
"""
    # needsExecutionTool = true: FMI 2.0 (section 2.4) asks for the external resources in
    # documentation/externalDependencies.{txt|html}
    deps = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(md.modelName)}: external
dependencies</title></head>
<body>
<h1>{e(md.modelName)}: what the host must provide (needsExecutionTool = true)</h1>
<ul>
<li>CPython &gt;= {py} embedded in the host process: the FMU's binary (pythonfmu 0.7.0)
runs the FMU's Python code in the host's interpreter.</li>
<li>Python packages: {e(", ".join(spec.requirements) or "none")} (resources/requirements.txt),
importable by that interpreter.</li>
<li>Linux, non-Python hosts: LD_PRELOAD of libpython3.X.so and PYTHONHOME/PYTHONPATH;
Windows: python3.dll on PATH; no macOS binary.</li>
</ul>
<p>The native build of the same component (fmus/native, where it exists) needs none of
this.</p>
</body></html>
"""
    with zipfile.ZipFile(fmu, "a", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("documentation/index.html", page)
        z.writestr("documentation/externalDependencies.html", deps)
        if meta.license_text:
            z.writestr("documentation/licenses/license.txt", meta.license_text)


def build_fmu(spec: FmuSpec, out_dir: str | Path) -> Path:
    """Build `spec` into `out_dir/<name>.fmu`, validate it and return its path.

    Raises:
        FmuBuildError: a package, module or class is missing, the build failed, or
            `fmpy validate` reported problems (all listed in the message).
        VendoringError: a vendored file still imports a bare project package.
    """
    from fmpy.validation import validate_fmu
    from pythonfmu.builder import FmuBuilder

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = _collect(spec)
    meta = project_metadata()
    vendor = vendor_name(spec, _digest(spec, files))
    with tempfile.TemporaryDirectory(prefix="fmikit_") as tmp:
        stage = Path(tmp)
        script = _stage(spec, files, stage, vendor, meta)
        reqs = stage / "requirements.txt"
        reqs.write_text("".join(f"{r}\n" for r in spec.requirements), encoding="utf-8")
        sys.path.insert(0, str(stage))
        try:
            _check_slave(spec, vendor)
            _build_native(spec, stage / vendor, vendor)
            fmu = FmuBuilder.build_FMU(script, dest=out_dir / f"{spec.name}.fmu",
                                       project_files=[stage / vendor, reqs],
                                       **dict(spec.options))
        except FmuBuildError:
            raise
        except Exception as exc:
            raise FmuBuildError(f"FMU {spec.name}: pythonfmu build failed: "
                                f"{_unvendor(exc, vendor)}") from exc
        finally:
            _forget(stage, vendor, script.stem)
    _add_bytecode(Path(fmu))
    _add_documentation(Path(fmu), spec, meta)
    problems = validate_fmu(str(fmu))
    if problems:
        raise FmuBuildError(f"FMU {spec.name} ({fmu}) fails fmpy validate:\n  "
                            + "\n  ".join(problems))
    log.info("built %s (%s, %d bytes)", fmu, vendor, fmu.stat().st_size)
    return Path(fmu)
