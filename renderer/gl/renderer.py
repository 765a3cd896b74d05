"""The GPU room: turns a FrameState into pixels (H×W×4 uint8, top row first).

A frame, in order: the balloons' shadow map from the sun (passes that show the sun's light), then
into the canvas front to back, so the depth test rejects hidden fragments early: balloons (nearest
first), the chimneys, the terrain, the land beyond it (in the lit passes with one sample these
write the G-buffer, and the light passes then shade each pixel once: gl/canvas.py's GBuffer);
then the sun, and the sky only where nothing else is; then the samples are resolved, FXAA runs
(the beauty pass) and the canvas is read back into a preallocated buffer. Where the land is not
shaded as it is drawn (the G-buffer, the debug views), a view seen two frames running has the
land drawn once and copied into each frame, the balloons drawn over it (gl/static_layer.py): the
same bytes, as the land passes at equal depth (drawables.LAND_DEPTH_FUNC) and balloons do not.
"""

from __future__ import annotations

import typing

import moderngl
import numpy as np

from renderer.errors import GpuError
from renderer.frame.bakes import terrain_light
from renderer.frame.camera import direction_from_angles
from renderer.frame.exposure import exposure
from renderer.frame.lights import cluster_grid, lit_bounds, reaches_everything, table_order
from renderer.frame.lod import draw_order, envelope_lod
from renderer.frame.passes import PASS_LIST, PASSES, pass_index
from renderer.frame.sky_colours import sky_colours
from renderer.frame.state import FrameState
from renderer.frame.sun import sun_angular_radius
from renderer.frame.sun_view import terrain_corners
from renderer.frame.terrain_data import HeightField, height_field
from renderer.frame.tonemap import srgb_to_linear
from renderer.gl.canvas import Canvas
from renderer.gl.chimney_light import ChimneyLight, casters_texture
from renderer.gl.drawables import (
    DEFERRED,
    NO_FLAMES,
    Balloons,
    Chimneys,
    Drawable,
    Flames,
    Frame,
    Lighting,
    Sky,
    flame_rows,
    horizon_land,
    look_defines,
    sun,
    terrain,
)
from renderer.gl.layouts import INSTANCE, pack
from renderer.gl.light_table import LightTable
from renderer.gl.shaders import Uniforms, set_uniforms
from renderer.gl.shadow_map import SHADOW_SAMPLERS, ShadowMap, gl_matrix
from renderer.gl.static_layer import StaticLayer, bytes_per_pixel, fits, view_key
from renderer.gl.textures import (
    TextureUnits,
    color_texture,
    color_texture_array,
    data_texture,
    height_texture,
    last_mip_level,
)
from renderer.interrupts import held
from renderer.notices import warn
from renderer.scene.model import Scene

__all__ = ["PASSES", "Renderer"]

# Rendering upside down (y flipped in clip space) makes GL's first row the image's top row, so
# readback needs no flip. Winding flips with it.
_FLIP_Y = np.diag([1.0, -1.0, 1.0, 1.0])
_4K = 3840 * 2160


class Renderer:
    @held
    def __init__(
        self,
        ctx: moderngl.Context,
        scene: Scene,
        pass_name: str = "beauty",
        cull: bool = True,
        deferred: bool = True,
        truth: bool = False,
    ):
        """`cull=False`: every fragment sums every light, the reference culling is measured by.
        `deferred=False`: shade as drawn even where the G-buffer could (the reference it is
        checked against). `truth`: the surfaces alone, into the G-buffer with one sample (no
        blend across surfaces), unlit, for the ground truth to read (gl/truth.py)."""
        self.pass_index = pass_index(pass_name)
        shows = PASS_LIST[self.pass_index]
        self.ctx, self.scene = ctx, scene
        self.width, self.height = scene.output.width, scene.output.height
        ctx.front_face = "cw"  # meshes are counter-clockwise outside; _FLIP_Y mirrors them
        field = height_field(scene.terrain, scene.seed)
        self.units = units = TextureUnits()
        self.textures = _scene_textures(ctx, scene, field)  # by their samplers' names
        self.shadows = scene.look.balloon_shadows and shows.sun_shadows
        self.truth = truth
        wanted = 1 if truth else scene.output.samples
        samples = min(wanted, ctx.max_samples or 1)
        if samples < wanted:
            warn(f"output.samples={wanted}: the GL allows at most {samples}; using that")
        fxaa = scene.output.fxaa and shows.fxaa
        self.used = {"samples": samples, "fxaa": fxaa}  # what the manifest records
        deferred = (
            truth
            or deferred
            and shades_deferred(
                ctx.info["GL_RENDERER"], shows.lit, samples, self.width * self.height
            )
        )
        self.lights = LightTable(ctx, scene, cull)
        look = look_defines(scene, shows.sun_shadows) | self.lights.defines
        surface = look | DEFERRED if deferred else look
        self.balloons = Balloons(ctx, scene, surface)
        # Front to back: see the module's docstring. The land after the balloons.
        self.land: list[Drawable] = []
        uniforms = _scene_uniforms(scene, field, self.pass_index) | units.of(*self.textures)
        towards_sun = direction_from_angles(scene.sun.azimuth, scene.sun.elevation)
        if scene.look.chimneys:
            chimneys = Chimneys(ctx, scene, field, surface)
            self.land.append(chimneys)
            self.textures["u_chimney_light"] = ChimneyLight(
                ctx,
                chimneys.placed,
                field,
                typing.cast(moderngl.Texture, self.textures["u_height_map"]),
                towards_sun,
                sun_angular_radius(scene),
                uniforms,
            ).texture
            self.textures["u_chimney_casters"] = casters_texture(
                ctx, chimneys.placed, towards_sun, sun_angular_radius(scene)
            )
        self.land.append(terrain(ctx, scene, field, surface))
        if scene.look.horizon:
            self.land.append(horizon_land(ctx, scene, field, surface))
        self.surfaces: list[Drawable] = [self.balloons, *self.land]
        size = (self.width, self.height)
        self.canvas = Canvas(ctx, size, samples, fxaa, units["u_image"], deferred)
        g = self.canvas.gbuffer
        # The land draws the same in every frame of a view where it is not shaded as it is drawn
        # (gl/static_layer.py): into the G-buffer (its light kept too), or a debug view. Not for
        # the ground truth, whose G-buffer (gl/truth.py) is read whole, a frame at a time.
        target, clear = self.canvas.surfaces
        per_pixel = bytes_per_pixel(target, kept_light=g is not None)
        reusable = (
            not truth
            and (g is not None or not shows.lit)
            and fits(self.width * self.height, per_pixel)
        )
        self.lighting = Lighting(ctx, look, g, units, reusable) if g else None
        self.static_layer = StaticLayer(ctx, target, clear) if reusable else None
        # Flames give light: drawn in the passes that show the burners' (not in the debug views).
        self.flames = shows.lit and shows.name != "sun-only"
        flames = [Flames(ctx, scene)] if self.flames else []
        self.backdrop: list[Drawable] = [*flames, sun(ctx)]
        self.sky = Sky(ctx, size, units, reusable)
        drawn = [*self.surfaces, *([self.lighting] if self.lighting else []), *self.backdrop]
        drawn.append(self.sky)
        self.programs = tuple(p for d in drawn for p in d.programs)
        self.shadow_map = ShadowMap(
            ctx,
            scene.look.shadow_map if self.shadows else 1,
            scene.balloons.stretch,
            terrain_corners(scene.terrain.size, field.top),
        )
        self.pixels = np.empty((self.height, self.width, 4), dtype=np.uint8)
        # A name that no program uses fails here, at construction.
        if self.shadows:
            uniforms |= {
                "u_sun_spread": float(np.tan(sun_angular_radius(scene))),
                **units.of(*SHADOW_SAMPLERS),
            }
        if scene.look.detail:
            rock = typing.cast(moderngl.Texture, self.textures["u_texture_high"])
            uniforms["u_rock_mean"] = last_mip_level(rock)[:3]
        if scene.look.chimneys:
            uniforms |= units.of("u_chimney_light", "u_chimney_casters")
            uniforms["u_sun_angular_radius"] = sun_angular_radius(scene)
        set_uniforms(self.programs, uniforms)

    def draw(self, state: FrameState) -> Frame:
        """Draw a frame into the canvas (no readback); what it drew, planned."""
        frame = self._plan(state)
        uniforms = _frame_uniforms(frame)
        if self.scene.look.chimneys:  # the footprint a pixel spans, for the chimneys' light
            uniforms["u_pixel_spread"] = 2.0 / (state.camera.projection[1, 1] * self.height)
        set_uniforms(self.programs, uniforms)
        self.balloons.upload(frame)
        set_uniforms(self.programs, self.lights.upload(frame))
        if self.shadows:
            set_uniforms(self.programs, self.shadow_map.draw(frame, self.balloons, _FLIP_Y))
        # A sampler object bound to a unit overrides the filtering of whatever texture is there,
        # and stays bound: the shadow map's raw sampler, left by another renderer on this
        # context at a unit that is a mipmapped texture's here, would read that one unfiltered.
        self.ctx.clear_samplers()
        for name, texture in self.textures.items():
            texture.use(location=self.units[name])
        self.shadow_map.bind(*(self.units[name] for name in SHADOW_SAMPLERS))
        self.lights.bind()
        layer, view = self.static_layer, view_key(state)
        on_layer = layer is not None and layer.ready(view, lambda: self._draw_land(frame))
        if on_layer and self.sky.key != view:
            self.sky.keep(view)
        self.canvas.begin(surfaces_copied=on_layer)
        if layer is not None and on_layer:
            layer.copy_into()
            if self.lighting is not None and self.lighting.still_key != view:
                self.lighting.keep_still(view)
            self.balloons.draw(frame)
        else:
            self.balloons.draw(frame)
            self._draw_land(frame)
        if self.truth:  # the G-buffer is the result
            return frame
        if self.lighting is not None:
            self.lighting.draw(frame, still=on_layer)
        for drawable in self.backdrop:
            drawable.draw(frame)
        self.sky.draw(frame, kept=on_layer)
        self.canvas.finish()
        return frame

    def buffer(self) -> np.ndarray:
        """A frame's buffer, as `render` fills it."""
        return np.empty((self.height, self.width, 4), dtype=np.uint8)

    def _draw_land(self, frame: Frame) -> None:
        for drawable in self.land:
            drawable.draw(frame)

    @held
    def render(self, state: FrameState, out: np.ndarray | None = None) -> np.ndarray:
        """Draw and read back: H×W×4 uint8, top row first (into `out` if given)."""
        self.draw(state)
        out = self.pixels if out is None else out
        self.canvas.read_into(out)
        error = self.ctx.error
        if error != "GL_NO_ERROR":
            raise GpuError(f"OpenGL reported {error} while rendering frame {state.frame}")
        return out

    def _plan(self, state: FrameState) -> Frame:
        """Balloons nearest first, each envelope mesh with its own; their lights in the same
        order, those that reach every lit surface first (frame/lights.py)."""
        order = draw_order(state.positions, state.camera)
        # Which lights reach the whole lit box, tested where the GPU has them (float32).
        positions = state.light_position[order].astype(np.float32)
        t = self.scene.terrain
        box = lit_bounds(t.size, t.y_offset, state.positions, state.size)
        # The reference (cull=False) lists every light for every fragment.
        shared = reaches_everything(positions, state.light_range[order], *box) | (
            not self.lights.cull
        )
        table = table_order(shared)
        light_row = np.empty(len(order), dtype=np.float32)
        light_row[table] = np.arange(len(order))
        instances = pack(
            INSTANCE,
            in_placement=np.column_stack([state.positions[order], state.size[order]]),
            in_look=np.column_stack([state.yaw[order], state.texture[order], light_row]),
        )
        # Levels from the float32 rows, as the GPU places them.
        levels = envelope_lod(instances[:, :3], instances[:, 3], state.camera, self.height)
        grid = cluster_grid(state.camera, self.width, self.height)
        flames = flame_rows(state, self.scene.balloons.stretch) if self.flames else NO_FLAMES
        return Frame(state, order, instances, levels, grid, order[table], int(shared.sum()), flames)


def _scene_textures(
    ctx: moderngl.Context, scene: Scene, field: HeightField
) -> dict[str, moderngl.Texture | moderngl.TextureArray]:
    t, b, look, sun = scene.terrain, scene.balloons, scene.look, scene.sun
    baked = terrain_light(
        t,
        scene.seed,
        tuple(direction_from_angles(sun.azimuth, sun.elevation)),
        sun_angular_radius(scene),
        look.terrain_shadows,
        look.occlusion,
    )
    return {
        "u_height_map": height_texture(ctx, field.heights),
        "u_texture_low": color_texture(ctx, t.textures[0], "terrain.textures[0]"),
        "u_texture_high": color_texture(ctx, t.textures[1], "terrain.textures[1]"),
        "u_envelope_textures": color_texture_array(
            ctx, b.envelope_textures, "balloons.envelope_textures"
        ),
        "u_basket_texture": color_texture(ctx, b.basket_texture, "balloons.basket_texture"),
        "u_terrain_light": data_texture(ctx, baked),
    }


def _scene_uniforms(s: Scene, field: HeightField, pass_index: int) -> Uniforms:
    """What the lit programs read that stays the same all clip long."""
    t, sky, sun, light = s.terrain, s.sky, s.sun, s.balloons.light
    colours = sky_colours(s)
    return {
        "u_pass": pass_index,
        "u_exposure": exposure(s),
        "u_sun_color": tuple(srgb_to_linear(sun.color) * sun.intensity),
        "u_sun_display": tuple(sun.color),
        "u_sun_disc_gain": sun.disc_brightness,
        "u_ambient": colours.ambient,
        "u_ground_bounce": tuple(srgb_to_linear(sky.ground) * sky.ambient_intensity),
        "u_terrain_size": t.size,
        "u_sky_zenith": colours.zenith,
        "u_sky_horizon": colours.horizon,
        "u_sky_glow": colours.glow,
        "u_haze": sky.haze,
        "u_valley_haze": sky.valley_haze,
        "u_haze_height": sky.haze_height,
        "u_model": gl_matrix(np.diag([t.size, t.size, t.size, 1.0])),
        "u_y_offset": t.y_offset,
        "u_flat_normals": t.normals == "flat",
        "u_texel_size": 1.0 / field.dim,
        "u_low_limit": t.limits.low,
        "u_high_limit": t.limits.high,
        "u_texture_repeat": t.texture_repeat,
        "u_stretch": s.balloons.stretch,
        "u_glow": light.glow,
    }


def shades_deferred(gl_renderer: str, lit: bool, samples: int, pixels: int) -> bool:
    """Whether a frame shades deferred (glsl/gbuffer.glsl says why): the lit passes on a CPU
    rasteriser, which shades whole 4×4 blocks once per triangle that touches them. A GPU shades
    as it draws, as do multisampled frames (once per pixel and triangle rather than once per
    sample) and frames larger than 4K, whose G-buffer (48 bytes a pixel) would pass 400 MB."""
    software = any(name in gl_renderer.lower() for name in ("llvmpipe", "softpipe", "swrast"))
    return software and lit and samples == 1 and pixels <= _4K


def _frame_uniforms(frame: Frame) -> Uniforms:
    cam, sun, grid = frame.state.camera, frame.state.sun, frame.grid
    view_projection = _FLIP_Y @ cam.projection @ cam.view
    return {
        "u_view_projection": gl_matrix(view_projection),
        "u_inverse_view_projection": gl_matrix(np.linalg.inv(view_projection)),
        "u_camera_position": tuple(cam.position),
        "u_haze_far": cam.far,
        "u_sun_direction": tuple(sun.direction),
        "u_sun_position": tuple(sun.position),
        "u_sun_radius": sun.radius,
        "u_camera_forward": tuple(-cam.view[2, :3]),
        "u_tile_size": grid.tile,
        "u_tiles_x": grid.tiles_x,
        "u_tiles_y": grid.tiles_y,
        "u_slices": grid.slices,
        "u_cluster_near": grid.near,
        "u_slice_scale": grid.slice_scale,
    }
