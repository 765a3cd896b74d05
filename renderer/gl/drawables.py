"""The things a frame draws, each with its own programs, buffers and draw: the balloons, the
terrain, the land beyond it, the sun and the sky. The renderer holds them in draw order, sets the
scene's and the frame's uniforms on their `programs`, and gives each draw the frame's shared data
(`Frame`) explicitly; each sets the GL state it draws with."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Protocol

import moderngl
import numpy as np

from renderer.errors import GpuError
from renderer.frame import geometry, horizon, surfaces
from renderer.frame.chimneys import chimney_mesh, place_chimneys
from renderer.frame.lights import ClusterGrid
from renderer.frame.lod import ENVELOPE_LODS
from renderer.frame.patches import Patches, horizon_patches, in_view, runs, terrain_patches
from renderer.frame.state import FrameState
from renderer.frame.surfaces import SURFACE_LIST, Surface, surface_index
from renderer.frame.terrain_data import HeightField, grid_quads
from renderer.gl.canvas import GBuffer, full_screen_state
from renderer.gl.layouts import CHIMNEY, FLAME, INSTANCE, Layout, pack, row_bytes, vertex_format
from renderer.gl.shaders import Defines, build_program, set_uniforms
from renderer.gl.textures import TextureUnits
from renderer.scene.model import Scene

DEFERRED: Defines = {"DEFERRED": None}  # lit surfaces write the G-buffer; Lighting shades it


def program_defines(surface: Surface) -> Defines:
    """What the forward program of a kind of surface is compiled with (its light pass too):
    TERRAIN_SURFACE, the ground; CHIMNEY_SURFACE, the chimneys (the sky of the foot); ENVELOPE,
    balloon.vert/frag draw envelopes, else baskets and rigging."""
    return {surface.program: None} if surface.program else {}


def look_defines(scene: Scene, sun_shadows: bool) -> Defines:
    """The `look.*` features the lit programs are compiled with: a feature that is off is compiled
    out, as llvmpipe runs both sides of a branch (a uniform switch would save nothing).
    BALLOON_SHADOWS where the pass shows the sun's light; DETAIL on the ground only; CHIMNEY_LIGHT,
    what the chimneys take from the ground's sun and sky."""
    defines: Defines = {}
    if scene.look.balloon_shadows and sun_shadows:
        defines["BALLOON_SHADOWS"] = None
    if scene.look.chimneys:
        defines["CHIMNEY_LIGHT"] = None
    return defines | ({"DETAIL": None} if scene.look.detail else {})


@dataclass(frozen=True)
class Frame:
    """What one frame's drawables share, worked out before anything is drawn."""

    state: FrameState
    order: np.ndarray  # balloon indices nearest first: the order of instances
    instances: np.ndarray  # INSTANCE rows, in that order
    levels: np.ndarray  # each instance's envelope mesh (index into ENVELOPE_LODS)
    grid: ClusterGrid  # the light clusters the light table is binned into
    lights: np.ndarray  # the light table's rows, as balloon indices (frame/lights.table_order)
    shared: int  # how many of the first rows every fragment reads (the rest are binned)
    flames: np.ndarray  # FLAME rows of the burners that are bursting


class Drawable(Protocol):
    @property
    def programs(self) -> tuple[moderngl.Program, ...]: ...

    def draw(self, frame: Frame) -> None: ...


def mesh_array(
    ctx: moderngl.Context,
    program: moderngl.Program,
    mesh: geometry.Mesh,
    instances: moderngl.Buffer | None = None,
    indexed: bool = True,
    instance_layout: Layout = INSTANCE,
) -> moderngl.VertexArray:
    """A vertex array of `mesh` (and per-instance rows) as `program` reads them."""
    content = [(ctx.buffer(mesh.vertices.tobytes()), *vertex_format(mesh.layout, program))]
    if instances is not None:
        content.append((instances, *vertex_format(instance_layout, program, per_instance=True)))
    if not indexed:
        return ctx.vertex_array(program, content)
    return ctx.vertex_array(
        program, content, ctx.buffer(mesh.indices.tobytes()), index_element_size=4
    )


# The land (chimneys, terrain, the land beyond) passes at equal depth: of equally near fragments
# the last drawn is kept, the land's over a balloon's, whether the balloons were drawn before it
# (a frame that draws the land) or are drawn after it, over a copy (gl/static_layer.py).
LAND_DEPTH_FUNC = "<="


def draw_state(ctx: moderngl.Context, cull: bool, depth_func: str = "<") -> None:
    """Depth-tested, and back faces culled or not."""
    ctx.enable(moderngl.DEPTH_TEST)
    if cull:
        ctx.enable(moderngl.CULL_FACE)
        ctx.cull_face = "back"
    else:
        ctx.disable(moderngl.CULL_FACE)
    ctx.depth_func = depth_func


class Balloons:
    """Envelopes (one instanced draw per envelope mesh in use), then all baskets and rigging in
    one instanced draw; and the same meshes as depth only, for the sun's shadow map.

    Balloons are closed meshes wound counter-clockwise outside: their back faces are hidden, and
    culling them spares the rasteriser (a quarter of a 1,000-balloon frame on llvmpipe).

    Of equally near fragments the balloons keep the one drawn first (nearest first, failing at
    equal depth), and the land, drawn after them, the one drawn last (LAND_DEPTH_FUNC): where a
    balloon meets the land at equal depth the land's is kept, as it is where the balloons are
    drawn over a copy of the land (gl/static_layer.py). Either order gives the same bytes."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, look: Defines):
        self.ctx, n = ctx, scene.balloons.count
        self.envelope = build_program(
            ctx, "balloon.vert", "balloon.frag", look | program_defines(surfaces.ENVELOPE)
        )
        self.rigging = build_program(ctx, "balloon.vert", "balloon.frag", look)
        envelope_depth = build_program(
            ctx, "balloon.vert", "depth.frag", program_defines(surfaces.ENVELOPE)
        )
        rigging_depth = build_program(ctx, "balloon.vert", "depth.frag")
        self.programs = (self.envelope, self.rigging)
        self.depth_programs = (envelope_depth, rigging_depth)
        set_uniforms(self.depth_programs, {"u_stretch": scene.balloons.stretch})
        # One instance buffer for all baskets, one for each envelope mesh (LOD).
        self.instances = ctx.buffer(reserve=n * row_bytes(INSTANCE))
        self.placements = [ctx.buffer(reserve=n * row_bytes(INSTANCE)) for _ in ENVELOPE_LODS]
        spheres = [geometry.sphere(*lod) for lod in ENVELOPE_LODS]
        self.envelopes, self.envelope_depths = (
            [mesh_array(ctx, p, s, i) for s, i in zip(spheres, self.placements, strict=True)]
            for p in (self.envelope, envelope_depth)
        )
        rig = geometry.basket_and_rigging(scene.balloons.stretch)
        self.rig, self.rig_depth = (
            mesh_array(ctx, p, rig, self.instances, indexed=False)
            for p in (self.rigging, rigging_depth)
        )

    def upload(self, frame: Frame) -> None:
        """The frame's instances: all of them for the baskets, each envelope mesh its own."""
        self.instances.write(frame.instances.tobytes())
        for i, placements in enumerate(self.placements):
            placements.write(frame.instances[frame.levels == i].tobytes())

    def draw(self, frame: Frame) -> None:
        draw_state(self.ctx, cull=True)
        self._render(frame, self.envelopes, self.rig)

    def draw_depth(self, frame: Frame) -> None:
        self._render(frame, self.envelope_depths, self.rig_depth)

    def _render(
        self, frame: Frame, envelopes: list[moderngl.VertexArray], rig: moderngl.VertexArray
    ) -> None:
        for i, vao in enumerate(envelopes):
            count = int(np.count_nonzero(frame.levels == i))
            if count:
                vao.render(instances=count)
        rig.render(instances=len(frame.instances))


class Solid:
    """One program drawing one indexed mesh, both faces: the terrain (a ridge's far side is open
    to view at the horizon), the land beyond it, the sun. A mesh cut into `patches` is drawn
    only where a patch's box meets the camera's view."""

    def __init__(
        self,
        ctx: moderngl.Context,
        program: moderngl.Program,
        mesh: geometry.Mesh,
        patches: Patches | None = None,
        depth_func: str = "<",
    ):
        self.ctx, self.programs, self.patches = ctx, (program,), patches
        self.depth_func = depth_func
        if patches is not None:
            mesh = replace(mesh, indices=patches.indices)
        self.vao = mesh_array(ctx, program, mesh)

    def draw(self, frame: Frame) -> None:
        draw_state(self.ctx, cull=False, depth_func=self.depth_func)
        if self.patches is None:
            self.vao.render()
            return
        camera = frame.state.camera
        for first, count in runs(
            self.patches, in_view(self.patches, camera.projection @ camera.view)
        ):
            self.vao.render(first=first, vertices=count)


def terrain(ctx: moderngl.Context, scene: Scene, field: HeightField, look: Defines) -> Solid:
    """The height-mapped grid."""
    program = build_program(
        ctx, "terrain.vert", "terrain.frag", look | program_defines(surfaces.TERRAIN)
    )
    quads = grid_quads(scene.terrain, field)
    grid = geometry.grid(quads)
    return Solid(ctx, program, grid, terrain_patches(grid, field, quads), LAND_DEPTH_FUNC)


def horizon_land(ctx: moderngl.Context, scene: Scene, field: HeightField, look: Defines) -> Solid:
    """The land beyond the height map out to the horizon, shaded as the terrain (look.horizon)."""
    program = build_program(
        ctx, "horizon.vert", "terrain.frag", look | program_defines(surfaces.TERRAIN)
    )
    set_uniforms([program], horizon.horizon_uniforms(field))
    t = scene.terrain
    ring = horizon.horizon_ring(grid_quads(t, field), t.size)
    return Solid(ctx, program, ring, horizon_patches(ring, field), LAND_DEPTH_FUNC)


class Chimneys:
    """The fairy chimneys (look.chimneys): one instanced draw, both faces (the mesh is open at its
    sunk foot), placed once per scene."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, field: HeightField, look: Defines):
        self.ctx = ctx
        self.program = build_program(
            ctx, "chimney.vert", "chimney.frag", look | program_defines(surfaces.CHIMNEY)
        )
        self.programs = (self.program,)
        c = place_chimneys(field, scene.seed)  # none on a map without lower slopes
        self.placed, self.count = c, len(c.height)
        rows = np.zeros(row_bytes(CHIMNEY), np.uint8)  # a buffer is never empty
        if self.count:
            base = np.column_stack([c.base, c.height])
            shape = np.column_stack([c.foot, c.yaw, c.kinds])
            rows = pack(CHIMNEY, in_base=base, in_shape=shape)
        instances = ctx.buffer(rows.tobytes())
        self.vao = mesh_array(ctx, self.program, chimney_mesh(), instances, True, CHIMNEY)

    def draw(self, frame: Frame) -> None:
        if self.count:
            draw_state(self.ctx, cull=False, depth_func=LAND_DEPTH_FUNC)
            self.vao.render(instances=self.count)


class Flames:
    """The burners' flames, drawn into the lit picture after its shading (a flame gives light
    and takes none; it casts no shadow): one instanced draw of the balloons that are bursting."""

    def __init__(self, ctx: moderngl.Context, scene: Scene):
        self.ctx = ctx
        self.program = build_program(ctx, "flame.vert", "flame.frag")
        self.programs = (self.program,)
        self.rows = ctx.buffer(reserve=scene.balloons.count * row_bytes(FLAME))
        mesh = geometry.sphere(*ENVELOPE_LODS[-1])
        self.vao = mesh_array(ctx, self.program, mesh, self.rows, instance_layout=FLAME)

    def draw(self, frame: Frame) -> None:
        if not len(frame.flames):
            return
        self.rows.write(frame.flames.tobytes())
        draw_state(self.ctx, cull=False)
        self.vao.render(instances=len(frame.flames))


NO_FLAMES = np.empty((0, 6), np.float32)


def flame_rows(state: FrameState, stretch: float) -> np.ndarray:
    """FLAME rows of the bursting burners: from the burner just above the basket up into the
    envelope's mouth, longer and wider as the burst grows."""
    on = np.flatnonzero(state.burst > 1e-3)
    if not len(on):
        return NO_FLAMES
    size, level = state.size[on], state.burst[on]
    foot = state.positions[on] + np.outer((geometry.mouth_y(stretch) - 0.36) * size, [0, 1, 0])
    return pack(
        FLAME,
        in_flame=np.column_stack([foot, 0.62 * size * level]),
        in_shape=np.column_stack([0.12 * size * (0.5 + 0.5 * level), level]),
    )


def sun(ctx: moderngl.Context) -> Solid:
    """The sun's disc: the finest envelope sphere, scaled and placed in the vertex shader."""
    program = build_program(ctx, "sun.vert", "sun.frag")
    return Solid(ctx, program, geometry.sphere(*ENVELOPE_LODS[0]))


class Lighting:
    """The deferred light pass: each pixel's kind of surface drawn as a depth, then a full-screen
    triangle per kind, at that depth and tested equal to it, shading its pixels of the G-buffer
    once each (glsl/light.frag); then back to the canvas, whose depth the sun and sky test.

    For a still view (gl/static_layer.py) the land's pixels' still light and haze (what no balloon
    changes: lighting.glsl's StillLight) are kept once, drawn from the land's G-buffer before the
    balloons, and the land's light passes of its frames read them instead of working them out."""

    def __init__(
        self,
        ctx: moderngl.Context,
        look: Defines,
        gbuffer: GBuffer,
        units: TextureUnits,
        keeps_light: bool = True,
    ):
        """`keeps_light`: the still views' programs and textures are made (see the class)."""
        names = ("u_gbuffer_position", "u_gbuffer_normal", "u_gbuffer_albedo")
        self.ctx, self.gbuffer, self.units = ctx, gbuffer, tuple(units[n] for n in names)

        def light_program(kind: Surface, defines: Defines | None = None) -> moderngl.Program:
            kind_defines = program_defines(kind) | {"LIGHT_PASS": surface_index(kind)}
            return build_program(
                ctx, "light.vert", "light.frag", look | kind_defines | (defines or {})
            )

        whole = [light_program(kind) for kind in SURFACE_LIST]
        land = _LAND if keeps_light else ()
        keeps = [light_program(kind, {"KEEP_STILL_LIGHT": None}) for kind in land]
        stills = [light_program(kind, {"STILL_LIGHT": None}) for kind in land]
        self.programs = (*whole, *keeps, *stills)
        kinds = build_program(ctx, "sky.vert", "kinds.frag")
        set_uniforms([*self.programs, kinds], units.of(*names))
        if keeps_light:
            set_uniforms(stills, units.of(*_STILL))
        self.kinds = ctx.vertex_array(kinds, [])
        self.passes = [ctx.vertex_array(program, []) for program in whole]
        still_of = dict(zip(land, stills, strict=True))
        self.still_passes = [
            ctx.vertex_array(still_of[kind], []) if kind in still_of else whole_pass
            for kind, whole_pass in zip(SURFACE_LIST, self.passes, strict=True)
        ]
        self.keep_passes = [ctx.vertex_array(program, []) for program in keeps]
        size = gbuffer.textures[0].size
        self.kept = KeptLight(ctx, size, units) if keeps_light else None
        self.still_key: bytes | None = None  # the view whose still light is kept

    def keep_still(self, key: bytes) -> None:
        """Keep the still light of the land the G-buffer holds (no balloons yet), for view `key`;
        the G-buffer is bound again after."""
        if self.kept is None:
            raise ValueError("this Lighting keeps no light (keeps_light=False)")
        ctx, g = self.ctx, self.gbuffer
        for texture, unit in zip(g.textures, self.units, strict=True):
            texture.use(location=unit)
        self.kept.target.use()
        ctx.clear(0.0, 0.0, 0.0, 0.0)
        full_screen_state(ctx)
        for keep in self.keep_passes:
            keep.render(moderngl.TRIANGLES, vertices=3)
        self.still_key = key
        g.surfaces.use()

    def draw(self, frame: Frame, still: bool = False) -> None:
        """`still`: the land's pixels are those whose still light is kept."""
        ctx, g = self.ctx, self.gbuffer
        for texture, unit in zip(g.textures, self.units, strict=True):
            texture.use(location=unit)
        if still and self.kept is not None:
            for texture, unit in zip(self.kept.textures, self.kept.units, strict=True):
                texture.use(location=unit)
        g.kinds.use()
        draw_state(ctx, cull=False, depth_func="1")  # always: every pixel's kind
        self.kinds.render(moderngl.TRIANGLES, vertices=3)
        g.lit.use()
        ctx.depth_func = "=="
        for light_pass in self.still_passes if still else self.passes:
            light_pass.render(moderngl.TRIANGLES, vertices=3)
        g.target.use()


_LAND = (surfaces.TERRAIN, surfaces.CHIMNEY)  # the kinds a still view keeps the light of
_STILL = ("u_still_sky", "u_still_sun", "u_still_haze")  # their still light (glsl/light.frag)


class KeptLight:
    """The land's still light of a still view, per pixel: one RGBA32F texture per sampler of
    _STILL (static_layer.KEPT_LIGHT_BYTES a pixel), and the framebuffer that draws them."""

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], units: TextureUnits):
        try:
            self.textures = [ctx.texture(size, 4, dtype="f4") for _ in _STILL]
        except moderngl.Error as exc:
            raise GpuError(f"cannot allocate a {size[0]}x{size[1]} kept light: {exc}") from None
        for texture in self.textures:
            texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.target = ctx.framebuffer(self.textures)
        self.units = tuple(units[name] for name in _STILL)


class Sky:
    """A full-screen triangle on the far plane: drawn last, only where nothing else is.

    `keeps`: a still view's sky (it depends on the view alone) is drawn once into a texture of the
    canvas's format, whose bytes each of its frames writes back where nothing else is."""

    def __init__(
        self, ctx: moderngl.Context, size: tuple[int, int], units: TextureUnits, keeps: bool
    ):
        self.ctx = ctx
        self.program = build_program(ctx, "sky.vert", "sky.frag")
        self.vao = ctx.vertex_array(self.program, [])
        programs = [self.program]
        self.kept: tuple[moderngl.Texture, moderngl.Framebuffer, moderngl.VertexArray] | None
        self.kept = None
        if keeps:
            program = build_program(ctx, "sky.vert", "sky.frag", {"KEPT_SKY": None})
            set_uniforms([program], units.of("u_kept_sky"))
            try:
                texture = ctx.texture(size, 4)  # RGBA8, as the canvas
            except moderngl.Error as exc:
                raise GpuError(f"cannot allocate a {size[0]}x{size[1]} kept sky: {exc}") from None
            self.kept = (texture, ctx.framebuffer([texture]), ctx.vertex_array(program, []))
            self.kept_unit = units["u_kept_sky"]
            programs.append(program)
        self.programs = tuple(programs)
        self.key: bytes | None = None  # the view whose sky is kept

    def keep(self, key: bytes) -> None:
        """Draw the sky of view `key` whole into the kept texture (leaves it bound)."""
        if self.kept is None:
            raise ValueError("this Sky keeps none (keeps=False)")
        self.kept[1].use()
        full_screen_state(self.ctx)
        self.vao.render(moderngl.TRIANGLES, vertices=3)
        self.key = key

    def draw(self, frame: Frame, kept: bool = False) -> None:
        """`kept`: write the kept sky back instead of working it out."""
        draw_state(self.ctx, cull=False, depth_func="<=")  # where the clear depth is
        if kept and self.kept is not None:
            texture, _, vao = self.kept
            texture.use(location=self.kept_unit)
            vao.render(moderngl.TRIANGLES, vertices=3)
            return
        self.vao.render(moderngl.TRIANGLES, vertices=3)
