"""The GPU room: turns a FrameState into pixels (H×W×4 uint8, top row first).

Passes in order: sky (full-screen), sun sphere, terrain, envelopes (instanced), baskets and
rigging (instanced). Drawn into a multisampled framebuffer, resolved, read back into a
preallocated buffer.
"""

from __future__ import annotations

import moderngl
import numpy as np

from .. import geometry
from ..errors import GpuError, SceneError
from ..lights import bin_lights, cluster_grid
from ..lod import ENVELOPE_LODS, draw_order, envelope_lod
from ..motion import FrameState, srgb_to_linear
from ..notices import warn
from ..scene import Scene
from ..terrain_data import height_field
from .shaders import PASSES, build_program, set_uniforms
from .textures import color_texture, color_texture_array, height_texture

# Rendering upside down (y flipped in clip space) makes GL's first row the image's top row, so
# readback needs no flip. Winding flips with it.
_FLIP_Y = np.diag([1.0, -1.0, 1.0, 1.0])
_INSTANCE = "4f 3f/i"  # per balloon: centre + radius; yaw, texture layer, light index
_PER_BALLOON = ("in_placement", "in_look")
_INSTANCE_BYTES = 7 * 4
_UNIT = {"height": 0, "low": 1, "high": 2, "envelopes": 3, "basket": 4, "image": 5}


def _mat(m: np.ndarray) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()  # GL wants column-major


class Renderer:
    def __init__(self, ctx: moderngl.Context, scene: Scene, pass_name: str = "beauty"):
        if pass_name not in PASSES:
            raise SceneError(f"--pass: unknown pass '{pass_name}' (one of {', '.join(PASSES)})")
        self.ctx, self.scene = ctx, scene
        self.pass_index = PASSES.index(pass_name)
        self.width, self.height = scene.output.width, scene.output.height
        ctx.front_face = "cw"  # meshes are counter-clockwise outside; _FLIP_Y mirrors them
        self._build_programs()
        self._build_textures()
        self._build_geometry()
        self._build_framebuffers()
        self.pixels = np.empty((self.height, self.width, 4), dtype=np.uint8)
        self._static_uniforms()

    # --- set-up ----------------------------------------------------------------------------------

    def _build_programs(self) -> None:
        ctx = self.ctx
        self.sky = build_program(ctx, "sky.vert", "sky.frag")
        self.sun = build_program(ctx, "sun.vert", "sun.frag")
        self.terrain = build_program(ctx, "terrain.vert", "terrain.frag")
        self.envelope = build_program(ctx, "balloon.vert", "balloon.frag", {"ENVELOPE": None})
        self.rigging = build_program(ctx, "balloon.vert", "balloon.frag")
        self.fxaa_program = build_program(ctx, "sky.vert", "fxaa.frag")
        self.programs = (self.sky, self.sun, self.terrain, self.envelope, self.rigging)

    def _build_textures(self) -> None:
        ctx, t, b = self.ctx, self.scene.terrain, self.scene.balloons
        field = height_field(t, self.scene.seed)
        self.field = field
        self.textures = {
            "height": height_texture(ctx, field.heights),
            "low": color_texture(ctx, t.textures[0]),
            "high": color_texture(ctx, t.textures[1]),
            "envelopes": color_texture_array(ctx, b.envelope_textures),
            "basket": color_texture(ctx, b.basket_texture),
        }

    def _build_geometry(self) -> None:
        ctx, n = self.ctx, self.scene.balloons.count
        plane = geometry.grid(self.scene.terrain.quads)
        self.terrain_vbo = ctx.buffer(plane.vertices.tobytes())
        self.terrain_vao = ctx.vertex_array(
            self.terrain,
            [(self.terrain_vbo, "2f", "in_uv")],
            ctx.buffer(plane.indices.tobytes()),
            index_element_size=4,
        )
        # One instance buffer for all baskets, one for each envelope mesh (LOD) in use.
        self.instances = ctx.buffer(reserve=n * _INSTANCE_BYTES)
        self.envelopes = []
        for longitudes, latitudes in ENVELOPE_LODS:
            ball = geometry.sphere(longitudes, latitudes)
            vbo, ibo = ctx.buffer(ball.vertices.tobytes()), ctx.buffer(ball.indices.tobytes())
            placements = ctx.buffer(reserve=n * _INSTANCE_BYTES)
            vao = ctx.vertex_array(
                self.envelope,
                [(vbo, "3f 2f", "in_position", "in_uv"), (placements, _INSTANCE, *_PER_BALLOON)],
                ibo,
                index_element_size=4,
            )
            if not self.envelopes:  # the sun is drawn with the finest sphere, shared
                sphere_vbo, sphere_ibo = vbo, ibo
            self.envelopes.append((vao, placements))
        rig = geometry.basket_and_rigging(self.scene.balloons.stretch)
        self.rigging_vao = ctx.vertex_array(
            self.rigging,
            [
                (
                    ctx.buffer(rig.vertices.tobytes()),
                    "3f 3f 2f",
                    "in_position",
                    "in_normal",
                    "in_uv",
                ),
                (self.instances, _INSTANCE, *_PER_BALLOON),
            ],
        )
        self.sun_vao = ctx.vertex_array(
            self.sun, [(sphere_vbo, "3f 2x4", "in_position")], sphere_ibo, index_element_size=4
        )
        self.sky_vao = ctx.vertex_array(self.sky, [])
        self.fxaa_vao = ctx.vertex_array(self.fxaa_program, [])
        self.lights = ctx.buffer(reserve=max(n, 1) * 8 * 4)
        self.tiles = ctx.buffer(reserve=4096)

    def _build_framebuffers(self) -> None:
        ctx, size = self.ctx, (self.width, self.height)
        wanted = self.scene.output.samples
        self.samples = min(wanted, ctx.max_samples or 1)
        if self.samples < wanted:
            warn(f"output.samples={wanted}: the GL allows at most {self.samples}; using that")
        self.fxaa = self.scene.output.fxaa and self.pass_index == 0  # debug passes stay exact
        self.used = {"samples": self.samples, "fxaa": self.fxaa}  # what the manifest records
        try:
            depth = ctx.depth_renderbuffer(size)
            if self.fxaa:  # the picture lands in a texture, and FXAA draws it into `final`
                self.image = ctx.texture(size, 4)
                self.image.filter = (moderngl.LINEAR, moderngl.LINEAR)
                self.image.repeat_x = self.image.repeat_y = False
                self.resolved = ctx.framebuffer(self.image, depth)
                self.final = ctx.framebuffer(ctx.renderbuffer(size))
            else:
                self.resolved = ctx.framebuffer(ctx.renderbuffer(size), depth)
                self.final = self.resolved
            if self.samples > 1:
                self.target = ctx.framebuffer(
                    ctx.renderbuffer(size, samples=self.samples),
                    ctx.depth_renderbuffer(size, samples=self.samples),
                )
            else:
                self.target = self.resolved
        except moderngl.Error as exc:
            raise GpuError(f"cannot allocate a {size[0]}x{size[1]} framebuffer: {exc}") from None

    def _static_uniforms(self) -> None:
        s = self.scene
        t, sky, sun, light = s.terrain, s.sky, s.sun, s.balloons.light
        model = np.diag([t.size, t.size, t.size, 1.0])
        values = {
            "u_pass": self.pass_index,
            "u_exposure": sky.exposure,
            "u_sun_color": tuple(srgb_to_linear(sun.color) * sun.intensity),
            "u_sun_display": tuple(sun.color),
            "u_sun_disc_gain": sun.disc_brightness,
            "u_ambient": tuple(srgb_to_linear(sky.ambient) * sky.ambient_intensity),
            "u_sky_zenith": tuple(srgb_to_linear(sky.zenith)),
            "u_sky_horizon": tuple(srgb_to_linear(sky.horizon)),
            "u_sky_glow": tuple(srgb_to_linear(sky.glow) * sun.intensity),
            "u_haze": sky.haze,
            "u_model": _mat(model),
            "u_y_offset": t.y_offset,
            "u_flat_normals": t.normals == "flat",
            "u_texel_size": 1.0 / self.field.dim,
            "u_low_limit": t.limits.low,
            "u_high_limit": t.limits.high,
            "u_texture_repeat": t.texture_repeat,
            "u_stretch": s.balloons.stretch,
            "u_glow": light.glow,
            "u_height_map": _UNIT["height"],
            "u_texture_low": _UNIT["low"],
            "u_texture_high": _UNIT["high"],
            "u_envelope_textures": _UNIT["envelopes"],
            "u_basket_texture": _UNIT["basket"],
        }
        set_uniforms(self.programs, values)  # a name no program uses fails here, at construction
        set_uniforms([self.fxaa_program], {"u_image": _UNIT["image"]})

    # --- per frame -------------------------------------------------------------------------------

    def _frame_uniforms(self, state: FrameState) -> None:
        cam, sun = state.camera, state.sun
        view_projection = _FLIP_Y @ cam.projection @ cam.view
        values = {
            "u_view_projection": _mat(view_projection),
            "u_inverse_view_projection": _mat(np.linalg.inv(view_projection)),
            "u_camera_position": tuple(cam.position),
            "u_sun_direction": tuple(sun.direction),
            "u_sun_position": tuple(sun.position),
            "u_sun_radius": sun.radius,
            "u_camera_forward": tuple(-cam.view[2, :3]),
        }
        grid = self.grid = cluster_grid(cam, self.width, self.height)
        values.update(
            u_tile_size=grid.tile,
            u_tiles_x=grid.tiles_x,
            u_tiles_y=grid.tiles_y,
            u_slices=grid.slices,
            u_cluster_near=grid.near,
            u_slice_scale=grid.slice_scale,
        )
        set_uniforms(self.programs, values)

    def _upload_balloons(self, state: FrameState) -> None:
        """Balloons (and their lights) nearest first; each envelope mesh gets its own balloons."""
        order = draw_order(state.positions, state.camera)
        n = len(order)
        instances = np.empty((n, 7), dtype="f4")
        instances[:, :3] = state.positions[order]
        instances[:, 3] = state.size[order]
        instances[:, 4] = state.yaw[order]
        instances[:, 5] = state.texture[order]
        instances[:, 6] = np.arange(n)  # its light, in the same order
        self.instances.write(instances.tobytes())
        level = envelope_lod(instances[:, :3], instances[:, 3], state.camera, self.height)
        self.envelope_counts = []
        for i, (_, placements) in enumerate(self.envelopes):
            chosen = instances[level == i]
            placements.write(chosen.tobytes())
            self.envelope_counts.append(len(chosen))
        falloff = self.scene.balloons.light.falloff
        lights = np.empty((n, 8), dtype="f4")  # see PointLight in lighting.glsl
        lights[:, :3] = state.light_position[order]
        reach = state.light_range[order]
        lights[:, 3] = 1.0 / reach**2
        lights[:, 4:7] = (
            srgb_to_linear(state.light_color[order]) * state.light_intensity[order, None]
        )
        lights[:, 7] = 1.0 / falloff**2
        self.lights.write(lights.tobytes())
        tiles = bin_lights(lights[:, :3], reach, state.camera, self.grid)
        if tiles.nbytes > self.tiles.size:
            self.tiles.orphan(int(tiles.nbytes * 1.5))
        self.tiles.write(tiles.tobytes())

    def draw(self, state: FrameState) -> None:
        """Draw a frame into the framebuffer (no readback)."""
        ctx = self.ctx
        self._frame_uniforms(state)
        self._upload_balloons(state)
        self.target.use()
        ctx.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        for name, texture in self.textures.items():
            texture.use(location=_UNIT[name])
        self.lights.bind_to_storage_buffer(1)
        self.tiles.bind_to_storage_buffer(2)
        # Front to back, so the depth test rejects hidden fragments before they are shaded:
        # balloons (nearest first), terrain, the sun, and the sky only where nothing else is.
        # Balloons are closed meshes wound counter-clockwise outside: their back faces are hidden,
        # and culling them spares the rasteriser (a quarter of a 1,000-balloon frame on llvmpipe).
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.depth_func = "<"
        for (vao, _), count in zip(self.envelopes, self.envelope_counts, strict=True):
            if count:
                vao.render(instances=count)
        self.rigging_vao.render(instances=len(state.positions))
        # Not culled: the terrain (a ridge's far side is open to view at the horizon), the sun
        # and the full-screen sky triangle.
        ctx.disable(moderngl.CULL_FACE)
        self.terrain_vao.render()
        self.sun_vao.render()
        ctx.depth_func = "<="  # the sky triangle lies on the far plane, where the clear depth is
        self.sky_vao.render(moderngl.TRIANGLES, vertices=3)
        if self.target is not self.resolved:
            ctx.copy_framebuffer(self.resolved, self.target)
        if self.fxaa:
            self.final.use()
            ctx.disable(moderngl.DEPTH_TEST)
            self.image.use(location=_UNIT["image"])
            self.fxaa_vao.render(moderngl.TRIANGLES, vertices=3)

    def render(self, state: FrameState, out: np.ndarray | None = None) -> np.ndarray:
        """Draw and read back: H×W×4 uint8, top row first (into `out` if given)."""
        self.draw(state)
        out = self.pixels if out is None else out
        self.final.read_into(out, components=4)
        error = self.ctx.error
        if error != "GL_NO_ERROR":
            raise GpuError(f"OpenGL reported {error} while rendering frame {state.frame}")
        return out
