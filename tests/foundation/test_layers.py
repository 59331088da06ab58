"""The layers of the code base, and the one direction its imports go.

Every module's imports are read with ``ast`` (function-level imports included), never by running
it, so a layering mistake fails here even on a path no other test takes.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# Where each import name's source lives.
PACKAGES = {
    "palp_common": ROOT / "common" / "palp_common",
    "palp_protocol": ROOT / "protocol" / "palp_protocol",
    "palp_fw": ROOT / "firmware" / "palp_fw",
    "palp_sim": ROOT / "tools" / "palp_sim",
    "palp_tools": ROOT / "tools" / "palp_tools",
    "palp_host": ROOT / "host" / "palp_host",
}

# palp_host's layers, lowest first: a module may import its own layer and the ones below it.
HOST_LAYERS = ["palp_host", "palp_host.control", "palp_host.log", "palp_host.session",
               "palp_host.analysis", "palp_host.commands"]
# The root's own modules: ``palp_host`` (the version) is the floor; ``cli`` is the command line.
HOST_ROOT_MODULES = {"palp_host": "palp_host", "palp_host.cli": "palp_host.commands"}

# What each package may import of the others (palp_data is data, anyone may read it).
ALLOWED = {
    "palp_common": set(),
    "palp_protocol": set(),
    "palp_fw": set(),
    "palp_sim": {"palp_common"},
    "palp_tools": {"palp_common", "palp_protocol"},
    "palp_host": {"palp_common", "palp_protocol", "palp_tools", "palp_sim", "palp_fw"},
}
# The host's modules that wire the simulated board: the only ones that may touch the plant or firmware.
SIM_WIRING = {"palp_host.session.simboard", "palp_host.session.firmware_jit"}


def _module_name(pkg: str, path: Path) -> str:
    rel = path.relative_to(PACKAGES[pkg]).with_suffix("")
    parts = [pkg, *rel.parts]
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules():
    for pkg, folder in PACKAGES.items():
        for path in sorted(folder.rglob("*.py")):
            if "generated" in path.parts:
                continue
            yield pkg, _module_name(pkg, path), path


def _imports(module: str, path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the file, relative ones resolved."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            # ``from palp_host import topics`` imports a submodule: judge the submodule.
            out += [(node.lineno, f"{target}.{a.name}") for a in node.names]
    return out


def host_layer(name: str) -> str | None:
    """The layer a ``palp_host`` module belongs to (None for a name that is not one)."""
    if name in HOST_ROOT_MODULES:
        return HOST_ROOT_MODULES[name]
    for layer in reversed(HOST_LAYERS[1:]):
        if name == layer or name.startswith(layer + "."):
            return layer
    return None


def _target_host_layer(target: str) -> str:
    # ``palp_host.__version__`` or ``palp_host`` itself: the floor.
    layer = host_layer(target)
    return layer if layer is not None else "palp_host"


def violations() -> list[str]:
    found = []
    for pkg, module, path in _modules():
        where = str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)
        for line, target in _imports(module, path):
            top = target.split(".")[0]
            if top not in PACKAGES or top == pkg:
                if top == pkg == "palp_host":
                    mine, theirs = host_layer(module) or "palp_host", _target_host_layer(target)
                    if HOST_LAYERS.index(theirs) > HOST_LAYERS.index(mine):
                        found.append(f"{where}:{line}: {module} ({mine}) imports {target} from the "
                                     f"higher layer {theirs}")
                continue
            if top not in ALLOWED[pkg]:
                found.append(f"{where}:{line}: {pkg} may not import {top} ({target})")
            elif pkg == "palp_host" and top in ("palp_sim", "palp_fw") and module not in SIM_WIRING:
                found.append(f"{where}:{line}: only the simulated board's wiring ({', '.join(sorted(SIM_WIRING))}) "
                             f"may import {top}; {module} does")
    return found


def test_every_host_module_belongs_to_a_layer():
    strays = [m for pkg, m, _ in _modules() if pkg == "palp_host" and host_layer(m) is None and m != "palp_host"]
    assert strays == [], f"modules outside every layer (put them in a subpackage): {strays}"


def test_imports_only_go_down():
    assert violations() == []


def test_each_host_layer_says_what_it_may_import():
    for layer in HOST_LAYERS[1:]:
        init = PACKAGES["palp_host"].joinpath(*layer.split(".")[1:], "__init__.py")
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8"))) or ""
        assert "May import" in doc, f"{init.relative_to(ROOT)}: its docstring should say what it may import"


@pytest.mark.parametrize("source, expected", [
    ("from palp_host.session.runner import run_session\n", "higher layer palp_host.session"),
    ("def f():\n    import palp_sim\n", "may import palp_sim"),
])
def test_the_checker_catches_an_upward_import(tmp_path, monkeypatch, source, expected):
    # A throw-away control module with a bad import: the walk must report it.
    fake = tmp_path / "palp_host"
    (fake / "control").mkdir(parents=True)
    (fake / "control" / "bad.py").write_text(source)
    monkeypatch.setitem(PACKAGES, "palp_host", fake)
    assert any(expected in v for v in violations())


def test_the_plant_never_imports_the_host_or_the_firmware():
    bad = [v for v in violations() if v.startswith("tools/palp_sim")]
    assert bad == []
    sim_targets = {t.split(".")[0] for pkg, m, p in _modules() if pkg == "palp_sim" for _, t in _imports(m, p)}
    assert not sim_targets & {"palp_host", "palp_fw"}


# Planning documents that live outside this repository: its code and docs must not lean on them
# (the MicroPython toolchain beside it is a tool, found by path, not a document).
_OUTSIDE = ("DESIGN" + ".md", "FIELD" + "-NOTES", "STYLE" + ".md")


def test_no_file_cites_a_document_outside_the_repository():
    import subprocess

    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    cited = []
    for name in files:
        path = ROOT / name
        if path.suffix not in (".py", ".md", ".toml", ".txt", ".json", ".xml", ".mjs", "") or not path.is_file():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        cited += [f"{name}: {word}" for word in _OUTSIDE if word in text]
    assert cited == [], "move the fact into docs/ and cite that instead"
