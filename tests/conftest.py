"""Shared fixtures: one EGL context for the whole session (one per xdist worker; llvmpipe in CI),
tiny scenes; and the suite's tiers.

Tiers are markers, checked as the tests run so that none is forgotten:
- `gl`: needs an EGL OpenGL context. Given to every test that uses the `ctx` fixture; any other
  test that makes a context (an in-process render) must say so, or fails saying it must.
- `cli`: starts a Python process (the command line, as a user runs it): seconds a test. A test
  that starts one unmarked fails saying so.
- `slow`: an in-process test of a second or more (big renders, many frames, sweeps).
`make test-fast` runs `-m "not cli and not slow"` (in-process tests, GL included): the tier to
run while working, under a minute. `make test` runs everything, in 2 pytest-xdist workers: each
test still runs whole in one process (a module's fixtures are made in each worker that needs
them), so a test must not lean on another's files or order. Without EGL the `gl` and `cli`
tests are skipped with the reason, unless CAPPA_REQUIRE_GL=1 (make test and CI set it): then they
fail.
"""

from __future__ import annotations

import contextlib
import gc
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import moderngl
import numpy as np
import pytest

from renderer.resources import DEFAULT_SCENE
from renderer.scene.load import load_scene_text


def pytest_addoption(parser):
    parser.addoption(
        "--update-goldens",
        action="store_true",
        help="rewrite tests/golden/ from the current renderer (look at the pictures first)",
    )


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "ctx" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.gl)


_EGL: list[str | None] = []  # why no EGL context can be made here (None: it can), once known


def _egl_missing() -> str | None:
    if not _EGL:
        from renderer.errors import GpuError
        from renderer.gl.context import create_context

        try:
            create_context().release()
            _EGL.append(None)
        except GpuError as exc:
            _EGL.append(str(exc))
    return _EGL[0]


def pytest_runtest_setup(item):
    if item.get_closest_marker("gl") or item.get_closest_marker("cli"):
        missing = _egl_missing()
        if missing and os.environ.get("CAPPA_REQUIRE_GL") != "1":
            pytest.skip(f"no EGL here: {missing}")


@pytest.fixture(autouse=True)
def _tiers_are_marked(request, monkeypatch):
    """A test that makes a GL context or starts Python, unmarked, fails: its tier would lie."""
    node = request.node
    if not node.get_closest_marker("gl"):
        made = moderngl.create_context

        def create_context(*args, **kwargs):
            pytest.fail(f"{node.nodeid} makes a GL context: mark it @pytest.mark.gl")
            return made(*args, **kwargs)

        monkeypatch.setattr(moderngl, "create_context", create_context)
    if not node.get_closest_marker("cli"):
        popen_init = subprocess.Popen.__init__

        def init(self, args, *rest, **kwargs):
            program = args[0] if isinstance(args, (list, tuple)) else args
            if str(program) == sys.executable:
                pytest.fail(f"{node.nodeid} starts Python: mark it @pytest.mark.cli")
            popen_init(self, args, *rest, **kwargs)

        monkeypatch.setattr(subprocess.Popen, "__init__", init)


@pytest.fixture(scope="session", autouse=True)
def _bake_cache(tmp_path_factory):
    """Bakes and the scene's validator cached in the session's own folder, not the user's
    (subprocesses inherit it)."""
    os.environ["CAPPA_CACHE"] = str(tmp_path_factory.mktemp("cache"))


@pytest.fixture(scope="session", autouse=True)
def _bytecode_kept(tmp_path_factory):
    """The suite's Python processes (hundreds of them) keep their compiled bytecode, in the
    session's own folder, as any Python does by default: where PYTHONDONTWRITEBYTECODE is set,
    each one compiled cli/ and renderer/ again as it started (a sixth of a second of CPU each)."""
    os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
    os.environ["PYTHONPYCACHEPREFIX"] = str(tmp_path_factory.mktemp("pycache"))


@pytest.fixture(scope="session")
def ctx():
    from renderer.gl.context import create_context

    context = create_context()
    # A standalone context has no default framebuffer; transform-feedback tests need one bound.
    context.extra = context.simple_framebuffer((4, 4))
    yield context
    context.release()


@pytest.fixture
def glsl_probe(ctx, tmp_path, monkeypatch):
    """Runs GLSL on rows of input by transform feedback: `run(main, inputs, uniforms)` compiles a
    vertex shader `main` (with the library's chunks to include) that reads `vec3 in_a, in_b` and
    writes `vec4 v_out`, and returns v_out for each row of `inputs` (n × 3, or n × 6 for both)."""
    import moderngl

    import renderer.gl.shaders as shaders

    folder = tmp_path / "glsl"
    shutil.copytree(shaders.GLSL_DIR, folder)
    monkeypatch.setattr(shaders, "GLSL_DIR", folder)

    def run(main: str, inputs, uniforms=None, defines=None) -> np.ndarray:
        (folder / "probe.vert").write_text(main)
        program = shaders.build_program(ctx, "probe.vert", defines=defines, varyings=("v_out",))
        uniforms = uniforms or {}
        shaders.set_uniforms([program], {k: v for k, v in uniforms.items() if k in program})
        inputs = np.asarray(inputs, dtype="f4")
        rows = np.c_[inputs, np.zeros((len(inputs), 6 - inputs.shape[1]))].astype("f4")
        vbo = ctx.buffer(rows.tobytes())
        vao = ctx.vertex_array(program, [(vbo, "3f 3f", "in_a", "in_b")], skip_errors=True)
        out = ctx.buffer(reserve=len(rows) * 16)
        vao.transform(out, moderngl.POINTS, vertices=len(rows))
        result = np.frombuffer(out.read(), dtype="f4").reshape(-1, 4).copy()
        for thing in (vao, vbo, out, program):
            thing.release()
        return result

    return run


@pytest.fixture(autouse=True)
def _gl_stays_clean(request):
    """Every GL test starts with the session's context current (an earlier test may have made
    another one current: `execute`, `auto_jobs`) and its scratch framebuffer bound (one an earlier
    test bound may be released), and must leave the context without a pending error. What the
    test dropped is freed after it (the context frees dropped objects only in `gc()`, as a render
    does between frames): kept for the session, they grew one process past 12 GB."""
    context = request.getfixturevalue("ctx") if "ctx" in request.fixturenames else None
    if context is not None:
        context.__enter__()  # makes it current (its __exit__ would leave none current)
        context.extra.use()
    yield
    if context is not None:
        context.__enter__()
        gc.collect()  # a renderer in a reference cycle is dropped too
        # An object released by hand and then dropped is queued too, as an InvalidObject that
        # gc() cannot release (moderngl 5.13): there is nothing left to free of it.
        live = [o for o in context.objects if not isinstance(o, moderngl.InvalidObject)]
        context.objects.clear()
        context.objects.extend(live)
        context.gc()
        assert context.error == "GL_NO_ERROR"


SMALL = ["--size", "96x54", "output.samples=1"]  # CLI arguments for a tiny, quick render


def _command(args) -> list[str]:
    return [sys.executable, "-m", "cli.main", *map(str, args)]


def _env(extra=None) -> dict:
    return {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1]), **(extra or {})}


def cappa(*args, cwd=None, timeout=120, env=None):
    """The command line in a subprocess, as a user runs it."""
    return subprocess.run(
        _command(args), capture_output=True, text=True, cwd=cwd, timeout=timeout, env=_env(env)
    )


_LONG: list[subprocess.Popen] = []  # long commands of the running test, killed after it


@pytest.fixture(autouse=True)
def _no_long_command_outlives_its_test():
    """A failed or timed-out test must not leave a long render (and its workers) running."""
    yield
    while _LONG:
        process = _LONG.pop()
        if process.poll() is None:
            process.kill()
        with contextlib.suppress(ProcessLookupError):  # its group: workers too, parent gone or not
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def long_cappa(*args, started, new_session=True, probe: str | None = None) -> subprocess.Popen:
    """A command far longer than the test, returned once `started()` says work is flowing; in a
    process group of its own (as a terminal's Ctrl-C would reach it), so that teardown kills it
    with its workers whatever the test did. `probe`: Python run first, in the command's process
    (it ends by calling the command line's `main`)."""
    command = _command(args) if probe is None else [sys.executable, "-c", probe, *map(str, args)]
    process = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        start_new_session=new_session,
    )
    _LONG.append(process)
    deadline = time.time() + 60
    while time.time() < deadline and not started():
        time.sleep(0.1)
    return process


def probe(setup: str) -> str:
    """`long_cappa`'s probe: `setup` (Python, run in the command's process), then the command
    line, as `cappa` runs it."""
    return f"{setup}\nimport sys\nfrom cli.main import main\nsys.argv[0] = 'cappa'\nmain()\n"


def frames_after(wait: str) -> str:
    """A probe whose every frame runs `wait` (Python; `os` and `time` imported) before it is
    drawn: a render that lasts as long as the test needs, however fast the machine draws (tiny
    frames take milliseconds, less on a GPU)."""
    body = "".join(f"    {line}\n" for line in wait.splitlines())
    return probe(
        "import os, time\n"
        "from renderer.gl.renderer import Renderer\n"
        "render = Renderer.render\n"
        "def waited(self, *args, **kwargs):\n"
        f"{body}"
        "    return render(self, *args, **kwargs)\n"
        "Renderer.render = waited\n"
    )


def frames_held_while(hold: Path) -> str:
    """A probe whose frames wait while the file `hold` exists."""
    return frames_after(f"while os.path.exists({str(hold)!r}):\n    time.sleep(0.01)")


def frames_paced(seconds: float) -> str:
    """A probe whose frames take at least `seconds` each."""
    return frames_after(f"time.sleep({seconds!r})")


def encoding(folder: Path, parts: int = 1) -> bool:
    """Are frames flowing into ffmpeg under `folder`? (In `parts` partial outputs at once: ffmpeg
    has written the start of a segment in each.)"""
    written = {p.parent for p in folder.rglob("*.partial.d/segment-*") if p.stat().st_size > 0}
    return len(written) >= parts


def tiny(*overrides: str, text: str | None = None, base_dir=None):
    """The default scene at 160×90 (no antialiasing unless asked), with overrides."""
    source = DEFAULT_SCENE.read_text() if text is None else text
    return load_scene_text(
        source,
        [
            "output.width=160",
            "output.height=90",
            "output.samples=1",
            "output.fxaa=false",
            *overrides,
        ],
        base_dir=base_dir or DEFAULT_SCENE.parent,
    )
