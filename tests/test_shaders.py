"""The Python–GLSL contract: composition, located errors, shared #defines, strict uniforms."""

from __future__ import annotations

import re
import shutil

import moderngl
import numpy as np
import pytest

import renderer.gl.shaders as shaders
from renderer.errors import ShaderError
from renderer.frame import geometry
from renderer.frame.passes import PASS_LIST, PASSES
from renderer.frame.surfaces import SURFACE_LIST, surface_index
from renderer.gl.layouts import INSTANCE, POINT_LIGHT, fields, pack, vertex_format
from renderer.gl.renderer import Renderer
from renderer.gl.shaders import Source, build_program, set_uniforms
from renderer.gl.textures import NORMAL_STEP
from tests.conftest import tiny

CHUNKS = sorted(p.name for p in shaders.GLSL_DIR.glob("*.glsl"))
QUAD_VERT = "void main() { gl_Position = vec4(0.0); }\n"


@pytest.fixture
def glsl(tmp_path, monkeypatch):
    """A copy of the shader library that a test may add files to."""
    folder = tmp_path / "glsl"
    shutil.copytree(shaders.GLSL_DIR, folder)
    monkeypatch.setattr(shaders, "GLSL_DIR", folder)

    def write(name: str, text: str) -> str:
        (folder / name).write_text(text)
        return name

    return write


@pytest.mark.parametrize("chunk", CHUNKS)
def test_every_chunk_compiles_on_its_own(ctx, glsl, chunk):
    """A chunk includes what it uses: none relies on another being included before it."""
    glsl("alone.vert", QUAD_VERT)
    glsl(
        "alone.frag",
        f'#include "{chunk}"\nout vec4 f_alone;\nvoid main() {{ f_alone = vec4(1.0); }}\n',
    )
    build_program(ctx, "alone.vert", "alone.frag").release()


def test_a_compile_error_in_a_chunk_names_the_chunk_and_its_line(ctx, glsl):
    glsl("broken.glsl", "// a chunk\nfloat ok() { return 1.0; }\nfloat bad() { return nope; }\n")
    glsl(
        "main.frag", '#include "common.glsl"\n#include "broken.glsl"\nout vec4 c;\nvoid main() {}\n'
    )
    glsl("main.vert", QUAD_VERT)
    with pytest.raises(ShaderError) as error:
        build_program(ctx, "main.vert", "main.frag")
    assert "glsl/broken.glsl:3" in str(error.value) and "nope" in str(error.value)


def test_a_pass_name_that_python_does_not_define_fails_to_compile_where_it_is_used(ctx, glsl):
    glsl("v.vert", QUAD_VERT)
    glsl(
        "p.frag",
        '#include "common.glsl"\nout vec4 c;\nvoid main() {\n'
        "    c = vec4(float(u_pass == PASS_SHINY));\n}\n",
    )
    with pytest.raises(ShaderError) as error:
        build_program(ctx, "v.vert", "p.frag")
    assert "glsl/p.frag:4" in str(error.value) and "PASS_SHINY" in str(error.value)


def test_the_shared_defines_reach_glsl_with_pythons_values(ctx, glsl):
    """GLSL sees each pass's number, each surface kind's number and material, and the normals'
    texel step as Python has them."""
    kinds = [f"{s.define}{part}" for s in SURFACE_LIST for part in ("", "_SPECULAR", "_SHININESS")]
    names = [p.define for p in PASS_LIST] + kinds + ["NORMAL_STEP"]
    outputs = "".join(f"out float v_{i};\n" for i in range(len(names)))
    body = "".join(f"    v_{i} = float({name});\n" for i, name in enumerate(names))
    glsl("defines.vert", f"{outputs}void main() {{\n{body}    gl_Position = vec4(0.0);\n}}\n")
    varyings = tuple(f"v_{i}" for i in range(len(names)))
    program = build_program(ctx, "defines.vert", varyings=varyings)
    out = ctx.buffer(reserve=4 * len(names))
    vao = ctx.vertex_array(program, [])
    vao.transform(out, moderngl.POINTS, vertices=1)
    values = np.frombuffer(out.read(), dtype="f4")
    materials = [(surface_index(s), s.specular, s.shininess) for s in SURFACE_LIST]
    expected = [*range(len(PASSES)), *np.array(materials, "f4").ravel(), NORMAL_STEP]
    assert values.tolist() == expected
    for thing in (vao, out, program):
        thing.release()


def test_no_shader_writes_a_shared_constant_by_hand():
    """The passes and surface kinds are Python's list (frame/passes.py, frame/surfaces.py): a
    `#define` of one in a GLSL file would be a second copy to keep in step."""
    shared = re.compile(r"^\s*#define\s+(PASS_|SURFACE_(?!DEPTH))", re.M)
    copies = [p.name for p in shaders.GLSL_DIR.iterdir() if shared.search(p.read_text())]
    assert copies == []


def test_include_cycles_and_missing_files_are_named(glsl):
    glsl("a.glsl", '#include "b.glsl"\n')
    glsl("b.glsl", '#include "a.glsl"\n')
    glsl("top.frag", '#include "a.glsl"\nvoid main() {}\n')
    with pytest.raises(ShaderError, match=r"glsl/a\.glsl: included from itself via top\.frag"):
        Source("top.frag")
    glsl("lost.frag", '#include "nowhere.glsl"\nvoid main() {}\n')
    with pytest.raises(ShaderError, match=r"glsl/nowhere\.glsl: no such .* from glsl/lost\.frag"):
        Source("lost.frag")


def test_a_chunk_included_twice_is_composed_once(glsl):
    glsl("twice.frag", '#include "common.glsl"\n#include "atmosphere.glsl"\nvoid main() {}\n')
    text = Source("twice.frag").text
    assert text.count("vec3 srgb_to_linear(") == 1 and text.count("float whole_power(") == 1


def test_a_misspelt_uniform_is_an_error_naming_it(ctx):
    sky = build_program(ctx, "sky.vert", "sky.frag")
    set_uniforms([sky], {"u_exposure": 0.5})  # a name it uses is set
    assert sky["u_exposure"].value == 0.5
    with pytest.raises(ShaderError, match="uniform u_hazee: no shader program uses it"):
        set_uniforms([sky], {"u_exposure": 0.5, "u_hazee": 0.01})
    sky.release()


def test_a_uniform_python_sets_but_no_shader_declares_fails_at_renderer_construction(ctx, glsl):
    Renderer(ctx, tiny())  # every name the renderer sets today is used by some program
    haze = shaders.GLSL_DIR / "atmosphere.glsl"
    haze.write_text(haze.read_text().replace("u_haze", "u_hazy"))  # GLSL and Python disagree
    with pytest.raises(ShaderError, match="uniform u_haze: no shader program uses it"):
        Renderer(ctx, tiny())


def test_the_light_table_layout_is_the_glsl_struct():
    """POINT_LIGHT (what Python packs) and `struct PointLight` (what GLSL reads) name the same
    vec4 members in the same order: std430 then puts them at the same offsets."""
    text = (shaders.GLSL_DIR / "lighting.glsl").read_text()
    body = re.search(r"struct PointLight\s*\{(.*?)\};", text, re.S).group(1)
    members = re.findall(r"^\s*(vec4|vec3|vec2|float)\s+(\w+);", body, re.M)
    size = {"vec4": 4, "vec3": 3, "vec2": 2, "float": 1}
    assert [(name, size[kind]) for kind, name in members] == fields(POINT_LIGHT)
    assert all(count == 4 for _, count in fields(POINT_LIGHT))  # std430: no hidden padding


def test_instance_rows_are_what_the_balloon_shaders_read(ctx):
    """Every program that draws balloons reads INSTANCE's attributes at INSTANCE's widths, and a
    packed row puts each field where the format says."""
    for fragment in ("balloon.frag", "depth.frag"):
        for defines in ({"ENVELOPE": None}, {}):
            program = build_program(ctx, "balloon.vert", fragment, defines)
            assert vertex_format(INSTANCE, program, per_instance=True) == (
                "4f 3f/i",
                "in_placement",
                "in_look",
            )
            program.release()
    rows = pack(INSTANCE, in_placement=np.ones((2, 4)), in_look=np.full((2, 3), 2.0))
    assert rows.dtype == np.float32 and rows.tolist() == [[1] * 4 + [2] * 3] * 2
    with pytest.raises(ValueError, match="in_look: 2 floats, the layout has 3"):
        pack(INSTANCE, in_placement=np.ones((2, 4)), in_look=np.ones((2, 2)))


def test_a_mesh_layout_skips_what_a_program_does_not_read_and_refuses_a_wrong_width(ctx, glsl):
    sphere = geometry.sphere(4, 3)
    sun = build_program(ctx, "sun.vert", "sun.frag")  # reads positions only
    assert vertex_format(sphere.layout, sun) == ("3f 2x4", "in_position")
    glsl("wide.vert", "in vec4 in_position;\nvoid main() { gl_Position = in_position; }\n")
    wide = build_program(ctx, "wide.vert")
    with pytest.raises(ShaderError, match="in_position: the buffer has 3 floats, GLSL reads 4"):
        vertex_format(sphere.layout, wide)
    for program in (sun, wide):
        program.release()


# GL's sampler types (a sampler uniform's gl_type): 2D, shadow, array, integer and multisample.
_SAMPLER_TYPES = {0x8B5E, 0x8B62, 0x8DC1, 0x8DC4, 0x8DCA, 0x8DD2, 0x9108, 0x8DCC, 0x8DCF}


@pytest.mark.slow
@pytest.mark.parametrize("overrides", [(), ("look.chimneys=false",), ("output.samples=4",)])
def test_every_sampler_has_a_unit_of_its_own(ctx, overrides):
    """Texture units are handed out by sampler name (gl/textures.py's TextureUnits): every sampler
    of every program is set to its name's unit, and no two names share one (an unset sampler
    would read unit 0, the height map)."""
    renderer = Renderer(ctx, tiny(*overrides))
    programs = [*renderer.programs, *renderer.balloons.depth_programs]
    units: dict[str, set[int]] = {}
    for program in programs:
        for name in program:
            member = program[name]
            if isinstance(member, moderngl.Uniform) and member.gl_type in _SAMPLER_TYPES:
                units.setdefault(name, set()).add(member.value)
    assert {"u_height_map", "u_texture_low", "u_envelope_textures"} <= set(units)
    assert all(values == {renderer.units[name]} for name, values in units.items()), units
    assert len({renderer.units[name] for name in units}) == len(units)
