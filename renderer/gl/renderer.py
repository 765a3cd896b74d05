"""The GPU room: turns a FrameState into pixels (H×W×4 uint8, top row first).

Passes in order: sky (full-screen), sun sphere, terrain, envelopes (instanced), baskets and
rigging (instanced). Drawn into a multisampled framebuffer, resolved, read back into a
preallocated buffer.
"""

from __future__ import annotations

import moderngl
import numpy as np

from renderer.errors import GpuError, SceneError
from renderer.frame import geometry, horizon
from renderer.frame.bakes import terrain_light
from renderer.frame.lights import bin_lights, cluster_grid, reaches_everything
from renderer.frame.lod import ENVELOPE_LODS, draw_order, envelope_lod
from renderer.frame.motion import (
    FrameState,
    direction_from_angles,
    srgb_to_linear,
    sun_angular_radius,
)
from renderer.frame.sun_view import balloon_spheres, fit_sun_view, terrain_corners
from renderer.frame.terrain_data import height_field
from renderer.gl.shaders import PASSES, build_program, set_uniforms
from renderer.gl.textures import color_texture, color_texture_array, data_texture, height_texture
from renderer.notices import warn
from renderer.scene.model import Scene

# Rendering upside down (y flipped in clip space) makes GL's first row the image's top row, so
# readback needs no flip. Winding flips with it.
_FLIP_Y = np.diag([1.0, -1.0, 1.0, 1.0])
_INSTANCE = "4f 3f/i"  # per balloon: centre + radius; yaw, texture layer, light index
_PER_BALLOON = ("in_placement", "in_look")
_INSTANCE_BYTES = 7 * 4
_UNIT = {"height": 0, "low": 1, "high": 2, "envelopes": 3, "basket": 4, "image": 5}
_UNIT.update(terrain_light=6, shadow_map=7, shadow_depths=8)
# Clip space (x, y, z in [-1, 1]) → texture coordinates and depth in [0, 1].
_TO_UNIT = np.array([[0.5, 0, 0, 0.5], [0, 0.5, 0, 0.5], [0, 0, 0.5, 0.5], [0, 0, 0, 1.0]])


def _mat(m: np.ndarray) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()  # GL wants column-major


class Renderer:
    def __init__(
        self, ctx: moderngl.Context, scene: Scene, pass_name: str = "beauty", cull: bool = True
    ):
        """`cull=False`: every fragment sums every light, the reference culling is measured by."""
        if pass_name not in PASSES:
            raise SceneError(f"--pass: unknown pass '{pass_name}' (one of {', '.join(PASSES)})")
        self.ctx, self.scene, self.cull = ctx, scene, cull
        self.pass_index = PASSES.index(pass_name)
        self.width, self.height = scene.output.width, scene.output.height
        ctx.front_face = "cw"  # meshes are counter-clockwise outside; _FLIP_Y mirrors them
        self._build_programs()
        self._build_textures()
        self._build_geometry()
        self._build_framebuffers()
        self._build_shadow_map()
        self.pixels = np.empty((self.height, self.width, 4), dtype=np.uint8)
        self._static_uniforms()

    # --- set-up ----------------------------------------------------------------------------------

    def _build_programs(self) -> None:
        ctx = self.ctx
        self.sky = build_program(ctx, "sky.vert", "sky.frag")
        self.sun = build_program(ctx, "sun.vert", "sun.frag")
        self.terrain = build_program(ctx, "terrain.vert", "terrain.frag", {"TERRAIN_SURFACE": None})
        self.envelope = build_program(ctx, "balloon.vert", "balloon.frag", {"ENVELOPE": None})
        self.rigging = build_program(ctx, "balloon.vert", "balloon.frag")
        self.envelope_depth = build_program(ctx, "balloon.vert", "depth.frag", {"ENVELOPE": None})
        self.rigging_depth = build_program(ctx, "balloon.vert", "depth.frag")
        self.fxaa_program = build_program(ctx, "sky.vert", "fxaa.frag")
        self.programs = (self.sky, self.sun, self.terrain, self.envelope, self.rigging)
        self.horizon = None
        if self.scene.look.horizon:  # the land beyond the map, shaded as the terrain
            terrain = {"TERRAIN_SURFACE": None}
            self.horizon = build_program(ctx, "horizon.vert", "terrain.frag", terrain)
            self.programs += (self.horizon,)

    def _build_textures(self) -> None:
        ctx, t, b = self.ctx, self.scene.terrain, self.scene.balloons
        field = height_field(t, self.scene.seed)
        self.field = field
        look, sun = self.scene.look, self.scene.sun
        baked = terrain_light(
            t,
            self.scene.seed,
            tuple(direction_from_angles(sun.azimuth, sun.elevation)),
            sun_angular_radius(self.scene),
            look.terrain_shadows,
            look.occlusion,
        )
        self.textures = {
            "height": height_texture(ctx, field.heights),
            "low": color_texture(ctx, t.textures[0], "terrain.textures[0]"),
            "high": color_texture(ctx, t.textures[1], "terrain.textures[1]"),
            "envelopes": color_texture_array(
                ctx, b.envelope_textures, "balloons.envelope_textures"
            ),
            "basket": color_texture(ctx, b.basket_texture, "balloons.basket_texture"),
            "terrain_light": data_texture(ctx, baked),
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
        if self.horizon:
            ring = horizon.horizon_ring(self.scene.terrain.quads, self.scene.terrain.size)
            self.horizon_vao = ctx.vertex_array(
                self.horizon,
                [(ctx.buffer(ring.vertices.tobytes()), "2f 1f", "in_uv", "in_distance")],
                ctx.buffer(ring.indices.tobytes()),
                index_element_size=4,
            )
        # One instance buffer for all baskets, one for each envelope mesh (LOD) in use.
        self.instances = ctx.buffer(reserve=n * _INSTANCE_BYTES)
        self.envelopes, self.envelope_depths = [], []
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
            depth_vao = ctx.vertex_array(
                self.envelope_depth,
                [(vbo, "3f 2f", "in_position", "in_uv"), (placements, _INSTANCE, *_PER_BALLOON)],
                ibo,
                index_element_size=4,
                skip_errors=True,  # the depth pass reads positions only
            )
            if not self.envelopes:  # the sun is drawn with the finest sphere, shared
                sphere_vbo, sphere_ibo = vbo, ibo
            self.envelopes.append((vao, placements))
            self.envelope_depths.append(depth_vao)
        rig = geometry.basket_and_rigging(self.scene.balloons.stretch)
        rig_vbo = ctx.buffer(rig.vertices.tobytes())
        self.rigging_vao, self.rigging_depth_vao = (
            ctx.vertex_array(
                program,
                [
                    (rig_vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv"),
                    (self.instances, _INSTANCE, *_PER_BALLOON),
                ],
                skip_errors=True,
            )
            for program in (self.rigging, self.rigging_depth)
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

    def _build_shadow_map(self) -> None:
        """The balloons' shadow map: a depth texture read twice, compared (PCF) and raw."""
        look, ctx = self.scene.look, self.ctx
        self.shadows = look.balloon_shadows and self.pass_index in (0, 1)  # beauty, sun-only
        side = look.shadow_map if self.shadows else 1
        try:
            self.shadow_depth = ctx.depth_texture((side, side))
        except moderngl.Error as exc:
            raise GpuError(f"cannot allocate a {side}x{side} shadow map: {exc}") from None
        self.shadow_depth.compare_func = "<="
        self.shadow_depth.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.shadow_depth.repeat_x = self.shadow_depth.repeat_y = False
        self.shadow_raw = ctx.sampler(
            texture=self.shadow_depth,
            filter=(moderngl.NEAREST, moderngl.NEAREST),
            compare_func="",
            repeat_x=False,
            repeat_y=False,
        )
        self.shadow_target = ctx.framebuffer(depth_attachment=self.shadow_depth)
        self.ground_box = terrain_corners(self.scene.terrain.size, self.field.top)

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
            "u_ground_bounce": tuple(srgb_to_linear(sky.ground) * sky.ambient_intensity),
            "u_balloon_shadows": int(self.shadows),
            "u_detail": s.look.detail,
            "u_sun_spread": float(np.tan(sun_angular_radius(s))),
            "u_terrain_size": t.size,
            "u_terrain_light": _UNIT["terrain_light"],
            "u_shadow_map": _UNIT["shadow_map"],
            "u_shadow_depths": _UNIT["shadow_depths"],
            "u_sky_zenith": tuple(srgb_to_linear(sky.zenith)),
            "u_sky_horizon": tuple(srgb_to_linear(sky.horizon)),
            "u_sky_glow": tuple(srgb_to_linear(sky.glow) * sun.intensity),
            "u_haze": sky.haze,
            "u_valley_haze": sky.valley_haze,
            "u_haze_height": sky.haze_height,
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
        if self.horizon:
            values.update(horizon.horizon_uniforms(self.field))
        set_uniforms(self.programs, values)  # a name no program uses fails here, at construction
        depth_programs = [self.envelope_depth, self.rigging_depth]
        set_uniforms(depth_programs, {"u_stretch": s.balloons.stretch})
        set_uniforms([self.fxaa_program], {"u_image": _UNIT["image"]})

    # --- per frame -------------------------------------------------------------------------------

    def _frame_uniforms(self, state: FrameState) -> None:
        cam, sun = state.camera, state.sun
        view_projection = _FLIP_Y @ cam.projection @ cam.view
        values = {
            "u_view_projection": _mat(view_projection),
            "u_inverse_view_projection": _mat(np.linalg.inv(view_projection)),
            "u_camera_position": tuple(cam.position),
            "u_haze_far": cam.far,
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
        everywhere = reaches_everything(lights[:, :3], reach, *self._lit_bounds(state)) | (
            not self.cull
        )
        tiles = bin_lights(lights[:, :3], reach, state.camera, self.grid, everywhere)
        if tiles.nbytes > self.tiles.size:
            self.tiles.orphan(int(tiles.nbytes * 1.5))
        self.tiles.write(tiles.tobytes())

    def _draw_shadow_map(self, state: FrameState) -> None:
        """Balloons' depth from the sun, into a map fitted around them this frame."""
        centres, radii = balloon_spheres(state.positions, state.size, self.scene.balloons.stretch)
        view = fit_sun_view(
            -state.sun.direction, centres, radii, self.ground_box, self.shadow_depth.width
        )
        # Flipped like the camera's (the winding stays the one the context expects).
        clip = _FLIP_Y @ view.matrix
        set_uniforms([self.envelope_depth, self.rigging_depth], {"u_view_projection": _mat(clip)})
        lookup = {
            "u_shadow_matrix": _mat(_TO_UNIT @ clip),
            "u_shadow_texel": view.texel,
            "u_shadow_depth": view.depth,
        }
        set_uniforms(self.programs, lookup)
        ctx = self.ctx
        self.shadow_target.use()
        ctx.clear(depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.depth_func = "<"
        # The faces turned away from the sun: a lit surface is then far in front of its own
        # depth in the map and never shadows itself, and what lies behind a balloon still does.
        ctx.cull_face = "front"
        for vao, count in zip(self.envelope_depths, self.envelope_counts, strict=True):
            if count:
                vao.render(instances=count)
        self.rigging_depth_vao.render(instances=len(state.positions))
        ctx.cull_face = "back"

    def _lit_bounds(self, state: FrameState) -> tuple[np.ndarray, np.ndarray]:
        """A box around every surface the point lights shade: the terrain and the balloons."""
        t = self.scene.terrain
        lo, hi = np.array([-0.5, 0.0, -0.5]) * t.size, np.array([0.5, t.y_offset, 0.5]) * t.size
        extent = 3.0 * state.size[:, None]  # envelope, stretch, basket
        lo = np.minimum(lo, (state.positions - extent).min(axis=0))
        hi = np.maximum(hi, (state.positions + extent).max(axis=0))
        return lo, hi

    def draw(self, state: FrameState) -> None:
        """Draw a frame into the framebuffer (no readback)."""
        ctx = self.ctx
        self._frame_uniforms(state)
        self._upload_balloons(state)
        if self.shadows:
            self._draw_shadow_map(state)
        self.target.use()
        ctx.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        for name, texture in self.textures.items():
            texture.use(location=_UNIT[name])
        self.shadow_depth.use(location=_UNIT["shadow_map"])
        self.shadow_raw.use(location=_UNIT["shadow_depths"])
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
        if self.horizon:
            self.horizon_vao.render()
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
