"""Colour textures' mip levels: made in numpy exactly as the GL makes them, and uploaded whole."""

from __future__ import annotations

import numpy as np
import pytest

from renderer.gl.textures import (
    color_texture,
    color_texture_array,
    last_mip_level,
    mip_chain,
    read_rgba,
)
from renderer.output.sinks import write_png
from renderer.resources import DEFAULT_SCENE
from renderer.scene.load import load_scene

FETCH = """#version 430
uniform sampler2D u_texture;
uniform int u_level;
out vec4 f_color;
void main() { f_color = texelFetch(u_texture, ivec2(gl_FragCoord.xy), u_level); }
"""
FETCH_LAYER = (
    FETCH.replace("sampler2D", "sampler2DArray")
    .replace("ivec2(gl_FragCoord.xy)", "ivec3(ivec2(gl_FragCoord.xy), u_layer)")
    .replace("uniform int u_level;", "uniform int u_level;\nuniform int u_layer;")
)
FULL_SCREEN = (
    "#version 430\nvoid main() { vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);"
    " gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0); }"
)


def gl_levels(ctx, rgba: np.ndarray) -> list[np.ndarray]:
    """What the GL's own glGenerateMipmap makes of an image: levels 1…"""
    texture = ctx.texture((rgba.shape[1], rgba.shape[0]), 4, rgba.tobytes())
    texture.build_mipmaps()
    levels, k = [], 1
    while rgba.shape[0] >> k:
        shape = (rgba.shape[0] >> k, rgba.shape[1] >> k, 4)
        levels.append(np.frombuffer(texture.read(level=k), np.uint8).reshape(shape))
        k += 1
    texture.release()
    return levels


def fetched(
    ctx, texture, level: int, size: int, layer: int | None = None, dtype: str = "f1"
) -> np.ndarray:
    """Every texel of one level of `texture` as the shaders read it (texelFetch), as RGBA of
    `dtype` (moderngl's: f1 bytes, f4 floats)."""
    source = FETCH if layer is None else FETCH_LAYER
    program = ctx.program(vertex_shader=FULL_SCREEN, fragment_shader=source)
    program["u_level"] = level
    if layer is not None:
        program["u_layer"] = layer
    texture.use(0)
    target = ctx.framebuffer([ctx.texture((size, size), 4, dtype=dtype)])
    target.use()
    ctx.vertex_array(program, []).render(vertices=3)
    pixels = target.read(components=4, dtype=dtype)
    return np.frombuffer(pixels, {"f1": np.uint8, "f4": np.float32}[dtype]).reshape(size, size, 4)


def bundled_images() -> list[np.ndarray]:
    scene = load_scene(DEFAULT_SCENE)
    paths = [
        *scene.terrain.textures,
        scene.balloons.basket_texture,
        scene.balloons.envelope_textures[0],
    ]
    return [read_rgba(p, "texture") for p in paths]


def test_the_numpy_mip_levels_are_the_gls_texel_for_texel(ctx):
    if "llvmpipe" not in ctx.info["GL_RENDERER"]:
        pytest.skip("the rounding matched is llvmpipe's; a GPU's own levels may round otherwise")
    rng = np.random.default_rng(3)
    images = [*bundled_images(), rng.integers(0, 256, (64, 64, 4), dtype=np.uint8)]
    for image in images:
        ours, theirs = mip_chain(image), gl_levels(ctx, image)
        assert ours is not None and len(ours) == len(theirs) == int(np.log2(image.shape[0]))
        for k, (a, b) in enumerate(zip(ours, theirs, strict=True), 1):
            assert np.array_equal(a, b), f"level {k} of a {image.shape[0]}² image"


def test_only_square_power_of_two_images_get_numpy_levels():
    assert mip_chain(np.zeros((48, 48, 4), np.uint8)) is None
    assert mip_chain(np.zeros((64, 32, 4), np.uint8)) is None
    assert [level.shape for level in mip_chain(np.zeros((4, 4, 4), np.uint8))] == [
        (2, 2, 4),
        (1, 1, 4),
    ]


@pytest.mark.parametrize("size", [(64, 64), (48, 80)])  # numpy's levels; the GL's (not square)
def test_a_colour_texture_samples_every_level_as_the_gl_mipmapped_one(ctx, tmp_path, size):
    rng = np.random.default_rng(5)
    image = rng.integers(0, 256, (*size[::-1], 4), dtype=np.uint8)
    image[..., 3] = 255
    path = tmp_path / "t.png"
    write_png(path, image)
    ours = color_texture(ctx, str(path), "t")
    reference = ctx.texture(size, 4, image.tobytes())
    reference.build_mipmaps()
    for k in range(int(np.log2(max(size))) + 1):
        n = max(min(size) >> k, 1)
        assert np.array_equal(fetched(ctx, ours, k, n), fetched(ctx, reference, k, n)), k
    last = np.frombuffer(reference.read(level=int(np.log2(max(size)))), np.uint8)[:4]
    assert last_mip_level(ours) == tuple(last / 255.0)


@pytest.mark.parametrize("n", [32, 24])  # numpy's levels; the GL's (not a power of two)
def test_a_texture_array_gets_every_layers_levels(ctx, tmp_path, n):
    rng = np.random.default_rng(6)
    paths = []
    for i in range(3):
        image = rng.integers(0, 256, (n, n, 4), dtype=np.uint8)
        image[..., 3] = 255
        paths.append(str(tmp_path / f"e{i}.png"))
        write_png(tmp_path / f"e{i}.png", image)
    ours = color_texture_array(ctx, tuple(paths), "e")
    data = np.stack([load_png(p) for p in paths])
    reference = ctx.texture_array((n, n, 3), 4, data.tobytes())
    reference.build_mipmaps()
    for layer in range(3):
        for k in range(int(np.log2(n)) + 1):
            a = fetched(ctx, ours, k, n >> k, layer)
            assert np.array_equal(a, fetched(ctx, reference, k, n >> k, layer)), (layer, k)


def load_png(path: str) -> np.ndarray:
    return read_rgba(path, "e")
