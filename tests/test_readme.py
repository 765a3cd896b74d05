"""The README's commands are the user's contract: each one is run here, as written, at a tiny size.

Every indented command block of README.md and of the pages in docs/ is run line by line in one
scratch folder (a `scenes/` link beside it, as in a checkout), each `cappa` call with `--size
96x54 --frames 12` appended (and `--frame-range`/`--frame` moved inside those frames); the status
must be 0, or the `exit N` its comment promises. `make` targets are checked by a dry run, and the
cappa command `make render` would run is run too. Dask commands run against a local cluster;
`/shared/` is a scratch folder.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
PAGES = [README, *(p.read_text(encoding="utf-8") for p in sorted((ROOT / "docs").glob("*.md")))]
TINY = {"--size": "96x54", "--frames": "12"}
SEGMENTS = "output.segment=3"  # MP4 segments of 3 frames, so 12 frames split in 4 shards
INSIDE_THE_FRAMES = {"--frame-range": "1-2", "--frame": "2"}  # appended: the last one given wins
SIZE_KEYS = ("--size", "output.width", "output.height")
_COMMENT = re.compile(r"\s+#\s.*$")


def command_blocks(text: str) -> list[list[str]]:
    """The indented blocks outside ``` fences, as their command lines (continuations joined)."""
    blocks, current, fenced, pending = [], [], False, ""
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        indented = line.startswith("    ") and not fenced
        if not indented and line.strip():
            if current:
                blocks.append(current)
            current = []
            continue
        code = pending + line.strip()
        if code.endswith("\\"):
            pending = code[:-1] + " "
            continue
        pending = ""
        if re.match(r"(cappa|make|for) ", code + " "):
            current.append(code)
    return [b for b in blocks + [current] if b]


def expected_status(line: str) -> int:
    comment = _COMMENT.search(line)
    promised = re.search(r"\bexit (\d+)", comment.group(0)) if comment else None
    return int(promised.group(1)) if promised else 0


def tiny_flags(command: str) -> list[str]:
    """What to append to one `cappa …` call so that it renders a few small frames."""
    words = command.split()
    sub = words[1] if len(words) > 1 else ""
    if sub not in ("render", "still", "state", "validate", "config", "variants"):
        return []
    extra = [] if any(k in command for k in SIZE_KEYS) else ["--size", TINY["--size"]]
    extra += ["--frames", TINY["--frames"], SEGMENTS]
    for flag, value in INSIDE_THE_FRAMES.items():
        if re.search(rf"{flag}\s", command):
            extra += [flag, value]
    return extra


def as_shell(line: str) -> str:
    """The line with every `cappa` call given its tiny flags (a shell function appends them)."""
    code = _COMMENT.sub("", line).replace("/shared/", "shared/")
    calls = re.findall(r"\bcappa\s[^;|&>]*", code)
    functions = []
    for i, call in enumerate(dict.fromkeys(calls)):
        name = f"cappa_{i}"
        extra = " ".join(shlex.quote(x) for x in tiny_flags(call))
        functions.append(f'{name}() {{ "$PYTHON" -m cli.main "$@" {extra}; }}')
        code = code.replace(call, name + call[len("cappa") :], 1)
    return "\n".join([*functions, code])


BLOCKS = [block for page in PAGES for block in command_blocks(page)]


@pytest.fixture(scope="module")
def dask_address():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        yield cluster.scheduler_address


def run_line(line: str, cwd: Path, env: dict) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["bash", "-c", as_shell(line)],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


@pytest.mark.cli
@pytest.mark.parametrize("block", BLOCKS, ids=[b[0][:40] for b in BLOCKS])
def test_every_readme_command_runs_with_the_status_it_promises(block, tmp_path, request):
    (tmp_path / "scenes").symlink_to(ROOT / "scenes")
    (tmp_path / "shared").mkdir()
    env = {**os.environ, "PYTHON": sys.executable, "PYTHONPATH": str(ROOT)}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    if any("--executor dask" in line for line in block):
        env["DASK_SCHEDULER_ADDRESS"] = request.getfixturevalue("dask_address")
    for line in block:
        if line.startswith("make "):
            target = line.split()[1]
            dry = subprocess.run(["make", "-n", target], cwd=ROOT, capture_output=True, text=True)
            assert dry.returncode == 0, f"{line}: {dry.stderr}"
            runs = [c for c in dry.stdout.splitlines() if re.match(r"\S*bin/cappa ", c)]
            for call in runs:  # what `make render` renders, at the tiny size
                result = run_line(re.sub(r"^\S*bin/cappa", "cappa", call), tmp_path, env)
                assert result.returncode == 0, f"{line} → {call}: {result.stderr}"
            continue
        result = run_line(line, tmp_path, env)
        assert result.returncode == expected_status(line), f"{line}\n{result.stderr}"
        assert "Traceback" not in result.stderr, f"{line}\n{result.stderr}"
        if result.returncode == 0 and (written := named_output(line)):
            assert (tmp_path / written).is_file(), f"{line}: no {written} where it said"


def named_output(line: str) -> str | None:
    """The file a command says it writes (`-o FILE`), where its name is literal."""
    match = re.search(r"-o\s+(\S+)", _COMMENT.sub("", line))
    if not match or "--shard" in line or "--list" in line:
        return None
    name = match.group(1).strip("'\"").replace("/shared/", "shared/")
    return None if re.search(r"[{#]", name) or not Path(name).suffix else name


def test_the_readme_has_the_commands_this_test_runs():
    lines = [line for block in BLOCKS for line in block]
    assert {"make render", "make test"} <= {line.split("#")[0].strip() for line in lines}
    subcommands = {line.split()[1] for line in lines if line.startswith("cappa ")}
    assert {"render", "still", "validate", "state", "config", "variants", "concat"} <= subcommands
    assert any(expected_status(line) == 2 for line in lines)  # the bad-input example


def test_every_make_target_the_readme_names_exists():
    for target in sorted({t for page in PAGES for t in re.findall(r"`make ([\w-]+)`", page)}):
        dry = subprocess.run(["make", "-n", target], cwd=ROOT, capture_output=True, text=True)
        assert dry.returncode == 0, f"make {target}: {dry.stderr}"


def test_make_setup_installs_what_the_package_imports_and_no_more():
    """`make setup` (what `make render` needs) installs [project] dependencies; the test tools are
    the dev extra. Every third-party module cli/ and renderer/ import is a runtime dependency
    (or an optional extra's, imported where it is used), and every runtime dependency is used."""
    import ast
    import tomllib
    from importlib.metadata import packages_distributions

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]

    def names(requirements) -> set[str]:
        return {re.split(r"[<>=!~\[ ;]", r)[0].lower().replace("_", "-") for r in requirements}

    runtime = names(project["dependencies"])
    extras = {extra: names(reqs) for extra, reqs in project["optional-dependencies"].items()}
    modules = set()
    for path in [*ROOT.glob("cli/*.py"), *ROOT.glob("renderer/**/*.py")]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                modules |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.split(".")[0])
    owners = packages_distributions()
    imported = {d.lower().replace("_", "-") for m in modules for d in owners.get(m, [])}
    imported.discard(project["name"])  # its own modules
    assert imported - runtime <= extras["dask"], "imported but not a runtime dependency"
    assert runtime - imported == set(), "a runtime dependency nothing imports (belongs in dev?)"
    assert {"pytest", "ruff", "imageio"} <= extras["dev"] and not {"pytest", "ruff"} & runtime


def test_every_look_key_is_described_in_the_schema_and_named_in_the_docs():
    # A look.* key is how a draft drops a feature with a cost: one line in `cappa schema`, and
    # named in docs/ where what it turns off is said.
    import dataclasses

    from renderer.scene.model import Look
    from renderer.scene.schema import json_schema

    described = json_schema()["$defs"]["Look"]["properties"]
    for field in dataclasses.fields(Look):
        text = described[field.name].get("description", "")
        assert text and "\n" not in text.split(" Range:")[0], field.name
        assert any(f"`look.{field.name}`" in page for page in PAGES), field.name
