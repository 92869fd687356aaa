"""The house rules of the code (issue 21): no import circles, and ``train``'s layers.

Every ``import`` of a washout_gym module in the three code folders counts: at the top of a
module, inside a function (a lazy import) and under ``if TYPE_CHECKING:`` alike, so a circle
cannot hide behind an import moved into a function. A ``from package import name`` counts as
an import of ``package.name`` when that is a module, else of ``package``. The graph is built from
the source (``ast``), not by importing anything.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("envs", "agents", "train")
# train's sub-packages, lowest first: a module may import its own sub-package and earlier ones.
TRAIN_LAYERS = ("common", "scenarios", "tuning", "evaluation", "learning", "diagnostics",
                "experiment", "commands")
# the top-level folders, lowest first: envs never imports agents or train; agents never train.
FOLDER_LAYERS = ("envs", "agents", "train")


def module_name(path: Path) -> str:
    """The dotted name a source file is installed under (``envs/util/io.py`` ->
    ``washout_gym.envs.util.io``; a package's ``__init__.py`` -> the package)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(["washout_gym", *parts])


def modules() -> dict[str, Path]:
    """Every module of the code folders, by dotted name."""
    out: dict[str, Path] = {}
    for folder in FOLDERS:
        for p in sorted((ROOT / folder).rglob("*.py")):
            out[module_name(p)] = p
    return out


def imports_of(path: Path, name: str, known: set[str]) -> dict[str, int]:
    """The washout_gym modules ``path`` imports, each with the first line that does."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: dict[str, int] = {}

    def add(target: str, line: int) -> None:
        while target and target not in known:  # an attribute of a module: the module
            target = target.rpartition(".")[0]
        if target and target != name:
            out.setdefault(target, line)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("washout_gym."):
                    add(alias.name, node.lineno)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, *([base] if base else [])])
            if not base.startswith("washout_gym"):
                continue
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                add(sub if sub in known else base, node.lineno)
    return out


def import_graph() -> dict[str, dict[str, int]]:
    """Module -> {imported module: line}, over the three code folders."""
    mods = modules()
    known = set(mods)
    return {name: imports_of(path, name, known) for name, path in mods.items()}


def circles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def describe(graph: dict[str, dict[str, int]], comp: list[str]) -> str:
    """A circle's edges with their lines, for the failure message."""
    members = set(comp)
    edges = [f"  {a} -> {b} (line {line})" for a in comp for b, line in graph[a].items()
             if b in members]
    return "\n".join(edges)


def layer(name: str) -> tuple[int, int] | None:
    """(folder rank, train sub-package rank) of a module; None for the top of ``train``."""
    parts = name.split(".")
    folder = FOLDER_LAYERS.index(parts[1])
    if parts[1] != "train":
        return folder, 0
    if len(parts) < 3:
        return None
    return folder, TRAIN_LAYERS.index(parts[2])


def test_no_import_circles():
    graph = import_graph()
    found = circles(graph)
    assert not found, "import circles:\n" + "\n\n".join(describe(graph, c) for c in found)


def test_imports_follow_the_layers():
    bad = []
    for a, targets in import_graph().items():
        la = layer(a)
        for b, line in targets.items():
            lb = layer(b)
            if la is None or lb is None:
                continue
            if lb > la:
                bad.append(f"{a} (line {line}) imports {b}, a later layer")
    assert not bad, "\n".join(bad)


def test_every_train_module_is_in_a_sub_package_with_a_docstring():
    train = ROOT / "train"
    loose = sorted(p.name for p in train.glob("*.py") if p.name != "__init__.py")
    assert not loose, f"modules at the top of train/ (put them in a sub-package): {loose}"
    subs = sorted(p.name for p in train.iterdir() if p.is_dir() and (p / "__init__.py").is_file())
    assert subs == sorted(TRAIN_LAYERS), subs
    for folder in [ROOT / f for f in FOLDERS] + [p.parent for f in FOLDERS
                                                  for p in (ROOT / f).rglob("__init__.py")]:
        doc = ast.get_docstring(ast.parse((folder / "__init__.py").read_text(encoding="utf-8")))
        where = folder.relative_to(ROOT)
        assert doc and len(doc.split()) >= 12, f"{where}/__init__.py: no docstring"


def test_every_package_is_installed():
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    for p in sorted({p.parent for f in FOLDERS for p in (ROOT / f).rglob("__init__.py")}):
        name = module_name(p / "__init__.py")
        assert f'"{name}"' in text, f"{name} is missing from pyproject's packages"


@pytest.mark.parametrize("source, expected", [
    ({"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}}, [["a", "b", "c"]]),
    ({"a": {"b": 1}, "b": {}, "c": {"c": 1}}, []),
    ({"a": {"b": 1}, "b": {"a": 1}, "c": {"d": 1}, "d": {"c": 1}}, [["a", "b"], ["c", "d"]]),
])
def test_the_circle_finder_finds_circles(source, expected):
    assert sorted(circles(source)) == expected


def test_lazy_and_relative_imports_count(tmp_path):
    pkg = tmp_path / "envs"
    pkg.mkdir()
    (pkg / "__init__.py").write_text('"""x."""\n')
    (pkg / "a.py").write_text("def f():\n    from washout_gym.envs.b import g\n    return g\n")
    (pkg / "b.py").write_text("from . import a\n")
    known = {"washout_gym.envs", "washout_gym.envs.a", "washout_gym.envs.b"}
    assert imports_of(pkg / "a.py", "washout_gym.envs.a", known) == {"washout_gym.envs.b": 2}
    assert imports_of(pkg / "b.py", "washout_gym.envs.b", known) == {"washout_gym.envs.a": 1}


def test_the_observation_table_and_the_config_name_the_same_blocks():
    from washout_gym.envs.config.observation import BLOCK_NAMES
    from washout_gym.envs.observation import BLOCKS

    assert tuple(b.signal for b in BLOCKS) == BLOCK_NAMES


def _code_map() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index("## Map of the code")
    return text[start:text.index("\n## ", start + 1)]


def test_the_readme_code_map_follows_the_tree():
    import re

    text = _code_map()
    rows = {m.group(1): m.group(2) for m in re.finditer(r"^\| `(train/\w+)/` \| (.*)\|$", text,
                                                        re.M)}
    named = {(ROOT / p) for p in re.findall(r"`((?:envs|agents|train)/[\w/]+\.py)`", text)}
    for sub, row in rows.items():
        named |= {ROOT / sub / f for f in re.findall(r"`(\w+\.py)`", row)}
    missing = sorted(str(p.relative_to(ROOT)) for p in named if not p.is_file())
    assert not missing, f"the README's code map names files that do not exist: {missing}"
    for sub in TRAIN_LAYERS:
        assert f"train/{sub}" in rows, f"the code map has no row for train/{sub}/"
        have = {p.name for p in (ROOT / "train" / sub).glob("*.py") if p.name != "__init__.py"}
        listed = set(re.findall(r"`(\w+\.py)`", rows[f"train/{sub}"]))
        if sub == "commands":
            listed |= have - {"cli.py"}  # "one thin module per subcommand"
        assert have <= listed, f"train/{sub}/ modules missing from the code map: {have - listed}"
