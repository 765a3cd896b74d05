"""The scene: frozen dataclasses with defaults for everything, validated by pydantic.

Colours are display (sRGB) values in [0, 1]; angles are degrees unless a name says otherwise;
lengths are world units (the terrain is `terrain.size` units wide). Ranges `[lo, hi]` are the
bounds that seeded random values are drawn from.
"""

from __future__ import annotations

import dataclasses
from dataclasses import field
from typing import Annotated, Literal

from pydantic import AfterValidator, ConfigDict, Field

MAX_PIXELS = 7680 * 4320  # 8K: a bigger frame is a typo, not a wish
MAX_FRAMES = 1_000_000
MAX_BALLOONS = 10_000


def _ordered(value: tuple[float, float]) -> tuple[float, float]:
    if value[0] > value[1]:
        raise ValueError(f"range [{value[0]}, {value[1]}] must be [low, high] with low <= high")
    return value


Unit = Annotated[float, Field(ge=0.0, le=1.0)]
Color = tuple[Unit, Unit, Unit]
Vec3 = tuple[float, float, float]
Range = Annotated[tuple[float, float], AfterValidator(_ordered)]
PositiveRange = Annotated[
    tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]], AfterValidator(_ordered)
]
Preset = Literal[
    "ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow"
]


def scene_type(cls):
    """A frozen dataclass whose unknown keys are errors."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    cls.__pydantic_config__ = ConfigDict(extra="forbid")
    return cls


@scene_type
class Output:
    width: Annotated[int, Field(ge=16, le=16384)] = 1280
    height: Annotated[int, Field(ge=16, le=16384)] = 720
    fps: Annotated[float, Field(gt=0, le=240)] = 30.0
    frames: Annotated[int, Field(ge=1, le=MAX_FRAMES)] = 300
    start: Annotated[float, Field(ge=0)] = 0.0  # scene time of frame 0, seconds
    # Antialiasing: FXAA by default, the best picture per millisecond on llvmpipe; 4× MSAA is
    # crisper at about twice the frame time (benchmarks/README.md).
    samples: Literal[1, 2, 4, 8] = 1  # MSAA samples per pixel
    fxaa: bool = True  # FXAA on the final picture (the beauty pass only)
    crf: Annotated[int, Field(ge=0, le=51)] = 20
    preset: Preset = "veryfast"
    # MP4: frames per independently encoded segment (closed GOP; a split falls on their bounds);
    # 60 costs ~N% in size against one continuous encode (benchmarks/README.md)
    segment: Annotated[int, Field(ge=3, le=MAX_FRAMES)] = 60

    def __post_init__(self) -> None:
        if self.width * self.height > MAX_PIXELS:
            raise ValueError(f"{self.width}x{self.height} is more than 8K ({MAX_PIXELS} pixels)")


@scene_type
class Camera:
    position: Vec3
    target: Vec3 = (0.0, 0.0, 0.0)
    fov: Annotated[float, Field(gt=5, lt=150)] = 45.0  # vertical, degrees


@scene_type
class Framing:
    """How the automatic camera is placed when the scene sets none."""

    fov: Annotated[float, Field(gt=5, lt=150)] = 40.0
    pitch: Annotated[float, Field(ge=-80, le=10)] = -12.0  # degrees; negative looks down
    azimuth: Annotated[float, Field(ge=-90, le=90)] = 20.0  # view direction from the sun's, degrees
    margin: Annotated[float, Field(ge=0, le=0.5)] = 0.06  # fraction of the frame kept free


@scene_type
class Limits:
    low: Unit = 0.16  # height-map units; below: the first (valley) texture
    high: Unit = 0.30  # above: the second (rock) texture

    def __post_init__(self) -> None:
        if not self.low < self.high:
            raise ValueError(f"limits.low ({self.low}) must be below limits.high ({self.high})")


@scene_type
class Noise:
    """The seeded fBm height map added to the base one (amplitude 0: the base map exactly)."""

    amplitude: Annotated[float, Field(ge=0, le=1)] = 0.06
    frequency: Annotated[float, Field(gt=0, le=64)] = 5.0  # features across the terrain
    octaves: Annotated[int, Field(ge=1, le=8)] = 5


@scene_type
class Terrain:
    heightmap: str = "heightmap.png"  # any grayscale PNG, 8 or 16 bit, square
    textures: tuple[str, str] = ("terrain_low.png", "terrain_high.png")
    texture_repeat: Annotated[float, Field(gt=0, le=256)] = 6.0
    size: Annotated[float, Field(gt=0, le=1e5)] = 80.0  # world width and depth
    y_offset: Annotated[float, Field(ge=0, le=10)] = 0.5  # the spec's Y_OFFSET, object space
    quads: Annotated[int, Field(ge=1, le=2048)] = 256  # per side
    limits: Limits = field(default_factory=Limits)
    noise: Noise = field(default_factory=Noise)
    # recomputed: the spec's finite-difference normals; flat: every normal (0, 1, 0), the
    # assignment's "before" picture.
    normals: Literal["recomputed", "flat"] = "recomputed"


@scene_type
class Sun:
    color: Color = (1.0, 0.62, 0.32)
    intensity: Annotated[float, Field(ge=0, le=100)] = 2.2
    azimuth: float = 0.0  # degrees around +Y from +Z towards +X; the sun is at -Z when 180
    elevation: Annotated[float, Field(ge=-10, le=90)] = 7.0
    distance: Annotated[float, Field(gt=0)] = 260.0  # of the drawn disc from the camera
    radius: Annotated[float, Field(gt=0)] = 9.0
    disc_brightness: Annotated[float, Field(ge=0, le=100)] = 2.0  # its light over the sky behind it


@scene_type
class Sky:
    zenith: Color = (0.16, 0.20, 0.38)
    horizon: Color = (0.95, 0.56, 0.36)
    glow: Color = (1.0, 0.55, 0.25)  # around the sun
    ambient: Color = (0.36, 0.42, 0.62)  # the sky's light from above
    ground: Color = (0.62, 0.40, 0.26)  # the sunlit land's bounce from below (ambient's intensity)
    ambient_intensity: Annotated[float, Field(ge=0, le=10)] = 0.24
    haze: Annotated[float, Field(ge=0, le=1)] = 0.006  # extinction per world unit
    valley_haze: Annotated[float, Field(ge=0, le=1)] = 0.01  # more of it at y = 0, thinning up
    haze_height: Annotated[float, Field(gt=0, le=1e4)] = 4.0  # where the valley's haze is 1/e
    exposure: Annotated[float, Field(gt=0, le=100)] = 1.0


@scene_type
class Look:
    """The picture's costlier parts, one key each so a draft turns off what it does not need
    (what each costs: benchmarks/README.md)."""

    terrain_shadows: bool = True  # ridges and chimneys shadow the land (baked once per scene)
    balloon_shadows: bool = True  # balloons shadow the land and each other (a map each frame)
    shadow_map: Annotated[int, Field(ge=256, le=8192)] = 2048  # the balloons' map, texels a side
    occlusion: bool = True  # valleys and ledges see less of the sky (baked once per scene)
    horizon: bool = True  # the land goes on beyond the height map to the horizon, under the haze
    detail: bool = True  # rock on cliffs, broad light and dark patches across the fields


@scene_type
class Light:
    """The point light each balloon carries at its burner."""

    # None (the default): each light draws a random hue from the seed, with saturation and value
    # from the ranges below. A list of colours: a palette each light picks one from (seeded), e.g.
    # [[1, 0.55, 0.18], [1, 0.7, 0.3]] for an all-warm look.
    colors: Annotated[
        tuple[Color, ...] | None,
        Field(
            min_length=1,
            description="null (default): a random hue per light from the seed (saturation and "
            "value in their ranges); a list of [r, g, b]: a palette each light picks from",
        ),
    ] = None
    saturation: Annotated[tuple[Unit, Unit], AfterValidator(_ordered)] = (0.55, 0.9)
    value: Annotated[tuple[Unit, Unit], AfterValidator(_ordered)] = (0.9, 1.0)
    intensity: PositiveRange = (1.5, 4.0)
    # How far a light reaches (its falloff is windowed to exactly 0 there). None (the default):
    # each light's own range from the picture, where even on a white surface it adds less than
    # half an 8-bit step after tone mapping (renderer/lights.py, light_reach). A number: every
    # light's range.
    range: Annotated[
        float | None,
        Field(
            gt=0,
            le=1e4,
            description="null (default): each light's own, where it adds under half an 8-bit "
            "step; a number: every light's range",
        ),
    ] = None
    falloff: Annotated[float, Field(gt=0, le=1e4)] = 6.0  # distance where it has fallen to 1/2
    glow: Annotated[float, Field(ge=0, le=10)] = 0.12  # burner light seen through the fabric
    offset: float = -1.55  # burner height relative to the envelope centre, in envelope radii


@scene_type
class Burn:
    at: Annotated[float, Field(ge=0)]  # seconds
    duration: Annotated[float, Field(gt=0)] = 2.0
    strength: Annotated[float, Field(ge=0, le=50)] = 1.5  # extra upward acceleration, m/s²


@scene_type
class Physics:
    """Balloons that fly by gravity, buoyancy, wind and scripted burner events."""

    count: Annotated[int, Field(ge=0, le=MAX_BALLOONS)] = 1
    gravity: Annotated[float, Field(ge=0, le=100)] = 9.81
    buoyancy: Annotated[float, Field(ge=0, le=100)] = 9.55  # lift of the warm air, m/s²
    drag: Annotated[float, Field(ge=0, le=10)] = 0.35  # relaxation towards the wind, 1/s
    wind: Annotated[float, Field(ge=0, le=50)] = 2.0  # typical wind speed, units/s
    wind_change: Annotated[float, Field(gt=0, le=10)] = 0.08  # how fast the wind turns, Hz
    burner: tuple[Burn, ...] = (Burn(at=1.0), Burn(at=6.0, duration=2.5), Burn(at=12.0, duration=3))
    start: Vec3 | None = None  # default: a seeded point inside the flight volume


@scene_type
class Waypoints:
    every: Annotated[int, Field(ge=0, le=MAX_BALLOONS)] = 4  # each n-th balloon; 0: none
    points: Annotated[int, Field(ge=3, le=64)] = 6
    speed: PositiveRange = (1.5, 3.0)  # units per second


@scene_type
class Balloons:
    count: Annotated[int, Field(ge=1, le=MAX_BALLOONS)] = 9
    center: tuple[float, float] = (0.0, 0.0)  # the common centre C in the XOZ plane
    height: Range = (22.0, 38.0)  # H, world y of each circle's centre
    radius: PositiveRange = (6.0, 32.0)  # R, each balloon a different one
    omega: Range = (0.04, 0.12)  # ω, radians per second
    bob_amplitude: Annotated[tuple[float, float], AfterValidator(_ordered)] = (0.25, 0.7)
    bob_omega: Range = (0.35, 0.8)  # ω_b of Δy = A·sin(ω_b·t), radians per second
    size: PositiveRange = (1.7, 2.2)  # envelope radius
    stretch: Annotated[float, Field(ge=0, le=2)] = 0.55  # envelope elongation below the equator
    envelope_textures: Annotated[tuple[str, ...], Field(min_length=5)] = tuple(
        f"envelope_{i}.png" for i in range(6)
    )
    basket_texture: str = "basket.png"
    light: Light = field(default_factory=Light)
    waypoints: Waypoints = field(default_factory=Waypoints)
    physics: Physics = field(default_factory=Physics)


@scene_type
class Scene:
    name: str = "cappadocia"
    seed: Annotated[int, Field(ge=0, le=2**63 - 1)] = 1
    output: Output = field(default_factory=Output)
    camera: Camera | None = None  # None: framed automatically
    framing: Framing = field(default_factory=Framing)
    terrain: Terrain = field(default_factory=Terrain)
    sun: Sun = field(default_factory=Sun)
    sky: Sky = field(default_factory=Sky)
    balloons: Balloons = field(default_factory=Balloons)
    look: Look = field(default_factory=Look)

    def frame_time(self, frame: int) -> float:
        """Scene time of a frame: time is an input, never a clock."""
        return self.output.start + frame / self.output.fps
