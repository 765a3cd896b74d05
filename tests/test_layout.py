"""The package layout is the architecture: each room of renderer/ imports only the rooms above it
in this list (docs/layout.md), so scene state, the frame's maths, GPU code, output
encoding and batch work stay in separate rooms."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "renderer"
ROOMS = ["scene", "frame", "gl", "output", "pipeline", "batch"]
# Used by every room, importing no room:
SHARED = {"errors", "interrupts", "notices", "resources", "__version__"}


def room_of(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "renderer" or len(parts) < 2 or parts[1] in SHARED:
        return None
    return parts[1]


def imported_rooms(path: Path) -> set[str]:
    rooms = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        rooms |= {room_of(name) for name in names} - {None}
    return rooms


def test_every_module_is_in_a_room():
    loose = {p.stem for p in ROOT.glob("*.py")} - SHARED - {"__init__", "pipeline"}
    assert not loose, f"modules outside a room: {sorted(loose)}"
    folders = {p.name for p in ROOT.iterdir() if p.is_dir() and not p.name.startswith(("_", "."))}
    assert folders == set(ROOMS) - {"pipeline"}


def test_rooms_import_only_the_rooms_above_them():
    wrong = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT)
        room = rel.parts[0] if len(rel.parts) > 1 else rel.stem
        if room not in ROOMS:
            assert imported_rooms(path) == set(), f"{rel} is shared but imports a room"
            continue
        allowed = set(ROOMS[: ROOMS.index(room) + 1])
        wrong += [f"{rel} imports renderer.{r}" for r in imported_rooms(path) - allowed]
    assert not wrong, wrong


def test_the_check_sees_a_backward_import(tmp_path):
    bad = tmp_path / "m.py"
    bad.write_text("from renderer.batch.jobs import Job\nimport renderer.gl.context\n")
    assert imported_rooms(bad) == {"batch", "gl"}


def test_the_cli_parses_calls_and_reports_and_never_touches_the_gl_itself():
    """Batch planning, stills and the GL report live in renderer/: cli/ imports no renderer.gl."""
    cli = ROOT.parent / "cli"
    wrong = [p.name for p in cli.glob("*.py") if "gl" in imported_rooms(p)]
    assert not wrong, wrong
    assert imported_rooms(cli / "batch.py") >= {"batch"}  # the check sees cli's imports at all
