"""The scene: frozen dataclasses with defaults for everything, validated by pydantic.

Colours are display (sRGB) values in [0, 1]; angles are degrees unless a name says otherwise;
lengths are world units (the terrain is `terrain.size` units wide). Ranges `[lo, hi]` are the
bounds that seeded random values are drawn from.

Every number is bounded here, in the schema, by construction: floats are finite (no NaN or inf
anywhere) and each field has a range that keeps the renderer's arithmetic and cost sensible, so
nothing downstream needs to guard against absurd input. The docstring under each field is its
description in `cappa schema` (the range is added from the bounds).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator
from dataclasses import field
from typing import TYPE_CHECKING, Annotated, Any, Literal, TypeVar, dataclass_transform

from annotated_types import Ge, GroupedMetadata, Gt, Le, Lt, MaxLen, MinLen

from renderer.errors import SceneError

if TYPE_CHECKING:
    from pydantic_core import CoreSchema

MAX_PIXELS = 7680 * 4320  # 8K: a bigger frame is a typo, not a wish
MAX_FRAMES = 1_000_000
MAX_BALLOONS = 10_000
MAX_PHYSICS = 64  # each one is integrated step by step from t = 0
MAX_TIME = 36_000.0  # seconds of scene time (10 h): the latest any frame may be
WORLD = 1e5  # world units: no coordinate, distance or height beyond this
MIN_LENGTH = 1e-3  # world units: a length, its square and 1/its square stay far from 0 and inf
MAX_LIST = 256  # entries in a list of colours, textures or burner events


# The model is read by pydantic but does not import it (a fifth of a second of every start):
# bounds are annotated_types constraints, which pydantic reads as those of its own Field.


class Bounds(GroupedMetadata):
    """A number's range or a text's or list's length, as in pydantic's Field(ge=…, max_length=…).

    Compared by identity, as a pydantic Field is: typing caches Annotated[...] by equal
    arguments, and Interval(ge=0) == Interval(ge=0.0) would give one field another's bounds
    (0.0 for 0 in its schema and its error messages)."""

    def __init__(self, *, gt: float | None = None, ge: float | None = None,
                 lt: float | None = None, le: float | None = None,
                 min_length: int | None = None, max_length: int | None = None):  # fmt: skip
        given = [(Gt, gt), (Ge, ge), (Lt, lt), (Le, le), (MinLen, min_length), (MaxLen, max_length)]
        self.constraints = [kind(value) for kind, value in given if value is not None]

    def __iter__(self) -> Iterator[object]:
        return iter(self.constraints)


@dataclasses.dataclass(frozen=True)
class Check:
    """`func` checks a value once its type has validated it (pydantic's AfterValidator)."""

    func: Callable[[Any], Any]

    def __get_pydantic_core_schema__(
        self, source: Any, handler: Callable[[Any], CoreSchema]
    ) -> CoreSchema:
        from pydantic_core import core_schema

        return core_schema.no_info_after_validator_function(self.func, handler(source))


def _ordered(value: tuple[float, float]) -> tuple[float, float]:
    if value[0] > value[1]:
        raise ValueError(f"range [{value[0]}, {value[1]}] must be [low, high] with low <= high")
    return value


AUTO_SEGMENTS = 8  # output.segment=0: at least this many segments, where they are 3 frames or more
AUTO_SEGMENT_MAX = 60  # frames, the most an auto segment has
MIN_SEGMENT_FRAMES = 3  # x264's largest B-frame delay (b-pyramid) + 1


def _segment(frames: int) -> int:
    if 0 < frames < MIN_SEGMENT_FRAMES:
        raise ValueError(f"a segment is at least {MIN_SEGMENT_FRAMES} frames (0: automatic)")
    return frames


def _printable(text: str) -> str:
    bad = next((c for c in text if ord(c) < 32 or 127 <= ord(c) < 160), None)
    if bad is not None:
        raise ValueError(f"control character U+{ord(bad):04X} is not allowed in a name or path")
    return text


def check_time(t: float, what: str) -> float:
    """A scene time given on the command line: finite, from 0 to MAX_TIME."""
    if not (math.isfinite(t) and 0 <= t <= MAX_TIME):
        raise SceneError(f"{what}: scene time must be from 0 to {MAX_TIME:g} s (got {t:g} s)")
    return t


Unit = Annotated[float, Bounds(ge=0.0, le=1.0)]
Color = tuple[Unit, Unit, Unit]
Coord = Annotated[float, Bounds(ge=-WORLD, le=WORLD)]
Vec3 = tuple[Coord, Coord, Coord]
Length = Annotated[float, Bounds(ge=MIN_LENGTH, le=WORLD)]
Rate = Annotated[float, Bounds(ge=-100, le=100)]  # radians per second
Range = Annotated[tuple[Coord, Coord], Check(_ordered)]
RateRange = Annotated[tuple[Rate, Rate], Check(_ordered)]
PositiveRange = Annotated[tuple[Length, Length], Check(_ordered)]
Time = Annotated[float, Bounds(ge=0, le=MAX_TIME)]
Text = Annotated[str, Bounds(min_length=1, max_length=4096), Check(_printable)]


class AssetFile:
    """Marks a field as a file the scene reads: resolved to a path on load, hashed by content in
    manifests (renderer/scene/assets.py walks the marked fields)."""


Asset = Annotated[Text, AssetFile]
Preset = Literal[
    "ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow"
]


_T = TypeVar("_T")
_CONFIG = {"extra": "forbid", "allow_inf_nan": False}  # a pydantic ConfigDict


def _whole_number(value: Any) -> Any:
    if isinstance(value, (bool, float)):
        raise ValueError("Input should be a whole number")
    return value


def _exact_types(schema: Any) -> Any:
    """The core schema with every int, float, bool and str taking only a value of its own type
    (an int is still a float). pydantic's lax mode would read '3', 3.0 and true as 3, and 1 or
    'yes' as true: a scene file says what it means, and a quoted number is a mistake to name.
    (pydantic's strict mode as a whole would also refuse YAML's lists for tuples and its
    mappings for dataclasses.) A literal of numbers gets a check of its own: its strict mode
    still takes true for 1 and 4.0 for 4."""
    if isinstance(schema, (list, tuple)):
        return type(schema)(_exact_types(item) for item in schema)
    if not isinstance(schema, dict):
        return schema
    for key, value in schema.items():
        schema[key] = _exact_types(value)
    kind = schema.get("type")
    if kind in ("int", "float", "bool", "str"):
        schema["strict"] = True
    if kind == "literal" and all(type(v) is int for v in schema["expected"]):
        from pydantic_core import core_schema

        return core_schema.no_info_before_validator_function(_whole_number, schema)
    return schema


def _exact_schema(cls: type, source: Any, handler: Callable[[Any], CoreSchema]) -> CoreSchema:
    return _exact_types(handler(source))  # type: ignore[no-any-return]


@dataclass_transform(frozen_default=True, field_specifiers=(dataclasses.field,))
def scene_type(cls: type[_T]) -> type[_T]:
    """A frozen dataclass whose unknown keys are errors, whose values must be of their field's
    own type (no '3' for 3) and whose floats are finite (its attribute docstrings are the
    schema's descriptions: renderer/scene/schema.py reads them)."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    cls.__pydantic_config__ = _CONFIG  # type: ignore[attr-defined]  # pydantic reads it
    cls.__get_pydantic_core_schema__ = classmethod(_exact_schema)  # type: ignore[attr-defined]
    return cls


@scene_type
class Output:
    """The frames: size, rate, length, antialiasing and H.264 settings."""

    width: Annotated[int, Bounds(ge=16, le=16384)] = 1280
    """Frame width in pixels (even for MP4; width x height at most 8K's pixel count)."""
    height: Annotated[int, Bounds(ge=16, le=16384)] = 720
    """Frame height in pixels (even for MP4)."""
    fps: Annotated[float, Bounds(ge=1e-3, le=240)] = 30.0
    """Frames per second of scene time."""
    frames: Annotated[int, Bounds(ge=1, le=MAX_FRAMES)] = 300
    """Number of frames in the clip."""
    start: Time = 0.0
    """Scene time of frame 0, seconds (the last frame must end by the maximum scene time)."""
    # Antialiasing: FXAA by default, the best picture per millisecond on llvmpipe; 4× MSAA is
    # crisper at about twice the frame time (benchmarks/README.md).
    samples: Literal[1, 2, 4, 8] = 1
    """MSAA samples per pixel."""
    fxaa: bool = True
    """FXAA on the final picture (the beauty pass only)."""
    crf: Annotated[int, Bounds(ge=0, le=51)] = 20
    """H.264 constant rate factor: lower is better and bigger."""
    preset: Preset = "veryfast"
    """x264 speed preset."""
    # MP4: frames per independently encoded segment (closed GOP; a split falls on their bounds),
    # 3 or more; 0 (automatic): frames // 8, from 3 to 60 (segment_frames).
    # Against one continuous encode of the default 300-frame clip, 37 (its automatic one) costs
    # +74% in size, 60 +30%, 120 +6% (benchmarks/README.md)
    segment: Annotated[int, Bounds(ge=0, le=MAX_FRAMES), Check(_segment)] = 0
    """MP4: frames per independently encoded segment (splits fall on its bounds); 0: by the clip."""

    @property
    def segment_frames(self) -> int:
        """Frames per MP4 segment. Automatic (0) follows the clip's length, never how it is
        split (so any split gives the same bytes): frames // 8, so that a CI matrix of up to 8
        shards works on any clip of 24 frames or more, as evenly as 8 allows, and none shorter
        than a long clip needs (60 frames from 480 on: a key frame every 2 s at 30 fps)."""
        if self.segment:
            return self.segment
        return min(AUTO_SEGMENT_MAX, max(MIN_SEGMENT_FRAMES, self.frames // AUTO_SEGMENTS))

    def __post_init__(self) -> None:
        if self.width * self.height > MAX_PIXELS:
            raise ValueError(f"{self.width}x{self.height} is more than 8K ({MAX_PIXELS} pixels)")
        end = self.start + (self.frames - 1) / self.fps
        if end > MAX_TIME:
            raise ValueError(
                f"the last frame would be at {end:g} s (start + (frames - 1) / fps); "
                f"scene time ends at {MAX_TIME:g} s"
            )


Fov = Annotated[float, Bounds(gt=5, lt=150)]
Easing = Literal["linear", "ease-in", "ease-out", "ease-in-out"]
Angle = Annotated[float, Bounds(ge=-360, le=360)]


def _looks_somewhere(position: tuple[float, ...], target: tuple[float, ...]) -> None:
    if max(abs(a - b) for a, b in zip(position, target, strict=True)) < 1e-6:
        raise ValueError(f"target {list(target)} is the position: it looks nowhere")


@scene_type
class Pose:
    """Where a camera is, what it looks at and how wide it sees."""

    position: Vec3
    """Eye position, world units."""
    target: Vec3 = (0.0, 0.0, 0.0)
    """The point looked at, world units."""
    fov: Fov = 45.0
    """Vertical field of view, degrees."""

    def __post_init__(self) -> None:
        _looks_somewhere(self.position, self.target)


@scene_type
class Orbit:
    """Round a point at a fixed radius and height, always looking at it."""

    radius: Length = 70.0
    """Distance from the point circled, across the ground, world units."""
    height: Coord = 6.0
    """Height above the point circled, world units."""
    speed: Angle = 6.0
    """Degrees a second round the point (6: a turn a minute); negative: clockwise from above."""
    start: Angle = 0.0
    """Degrees round the point at t = 0, from the side away from the sun (0: facing the sun)."""
    center: Vec3 | None = None
    """The point circled and looked at; null: the fleet's centre, halfway up balloons.height."""
    fov: Fov = 45.0
    """Vertical field of view, degrees."""


@scene_type
class Dolly:
    """From one pose to another over a span of the clip, eased; the first pose holds before it and
    the last after it."""

    start: Pose
    """The pose the move starts from."""
    end: Pose
    """The pose the move ends at."""
    span: Annotated[tuple[Time, Time], Check(_ordered)] | None = None
    """[from, to] scene times of the move, seconds; null: the clip's first frame to its last."""
    easing: Easing = "ease-in-out"
    """How the move starts and ends: linear, ease-in (from rest), ease-out (to rest), or both."""


@scene_type
class Follow:
    """Chasing one balloon from an offset, always looking at it; the chase smoothed so that the
    camera does not shake with the balloon's bob or its physics."""

    balloon: Annotated[int, Bounds(ge=0, lt=MAX_BALLOONS)] = 0
    """The balloon chased (its index, from 0: `cappa state` lists them)."""
    offset: Vec3 = (-24.0, 8.0, -30.0)
    """Where the camera is from the balloon's smoothed path, world units (x, y, z)."""
    smoothing: Annotated[float, Bounds(ge=0, le=120)] = 16.0
    """Seconds of the balloon's path (a Gaussian window, ±2σ) its place averages; 0: none."""
    fov: Fov = 40.0
    """Vertical field of view, degrees."""


@scene_type
class Key:
    """A keyframe: the camera's pose at a time."""

    time: Time
    """Scene time of the key, seconds."""
    position: Vec3
    """Eye position, world units."""
    target: Vec3 = (0.0, 0.0, 0.0)
    """The point looked at, world units."""
    fov: Fov = 45.0
    """Vertical field of view, degrees."""
    easing: Easing = "linear"
    """The move to the next key: ease-in starts it at rest, ease-out ends it at rest, or both."""

    def __post_init__(self) -> None:
        _looks_somewhere(self.position, self.target)


CAMERA_PATHS = ("orbit", "dolly", "follow", "keyframes")


@scene_type
class Camera:
    """The scene's camera: fixed (position, target, fov) or moving along one path (orbit,
    dolly, follow or keyframes). Absent: framed automatically, the sun in frame."""

    position: Vec3 | None = None
    """A fixed camera's eye position, world units."""
    target: Vec3 = (0.0, 0.0, 0.0)
    """A fixed camera's point looked at, world units."""
    fov: Fov = 45.0
    """A fixed camera's vertical field of view, degrees."""
    orbit: Orbit | None = None
    """Round a point (the fleet's centre), looking at it."""
    dolly: Dolly | None = None
    """From one pose to another, eased."""
    follow: Follow | None = None
    """Chasing one balloon."""
    keyframes: Annotated[tuple[Key, ...], Bounds(min_length=1, max_length=MAX_LIST)] | None = None
    """Poses at times, passed through smoothly (the first holds before it, the last after)."""

    def __post_init__(self) -> None:
        given = [name for name in ("position", *CAMERA_PATHS) if getattr(self, name) is not None]
        if len(given) != 1:
            what = f"{' and '.join(given)} both" if len(given) == 2 else "none of them"
            if len(given) > 2:
                what = f"{', '.join(given)} all"
            raise ValueError(
                "a camera is one of: position (fixed), orbit, dolly, follow, keyframes;"
                f" {what} given"
            )
        if self.position is not None:
            _looks_somewhere(self.position, self.target)


@scene_type
class Framing:
    """How the automatic camera is placed when the scene sets none."""

    fov: Annotated[float, Bounds(gt=5, lt=150)] = 40.0
    """Vertical field of view, degrees."""
    pitch: Annotated[float, Bounds(ge=-80, le=10)] = -12.0
    """View pitch, degrees; negative looks down."""
    azimuth: Annotated[float, Bounds(ge=-90, le=90)] = 20.0
    """View direction relative to the sun's azimuth, degrees."""
    margin: Annotated[float, Bounds(ge=0, le=0.5)] = 0.06
    """Fraction of the frame kept free around what is framed."""


@scene_type
class Limits:
    """Where the terrain's two textures blend, by height."""

    low: Unit = 0.16
    """Height-map units; below: the first (valley) texture."""
    high: Unit = 0.30
    """Height-map units; above: the second (rock) texture. Must be above low."""

    def __post_init__(self) -> None:
        if not self.low < self.high:
            raise ValueError(f"limits.low ({self.low}) must be below limits.high ({self.high})")


@scene_type
class Noise:
    """The seeded fBm height map added to the base one (amplitude 0: the base map exactly)."""

    amplitude: Annotated[float, Bounds(ge=0, le=1)] = 0.06
    """Height-map units added at most."""
    frequency: Annotated[float, Bounds(gt=0, le=64)] = 5.0
    """Features across the terrain."""
    octaves: Annotated[int, Bounds(ge=1, le=8)] = 5
    """Layers of ever finer detail."""


@scene_type
class Terrain:
    """The ground: a height map displacing a grid, textured by height."""

    heightmap: Asset = "heightmap.png"
    """Grayscale PNG (8 or 16 bit), square: path absolute, beside the scene, or bundled."""
    textures: tuple[Asset, Asset] = ("terrain_low.png", "terrain_high.png")
    """The valley and rock textures (image paths)."""
    texture_repeat: Annotated[float, Bounds(gt=0, le=256)] = 6.0
    """Texture repeats across the terrain."""
    size: Length = 80.0
    """World width and depth of the terrain, world units."""
    y_offset: Annotated[float, Bounds(ge=0, le=10)] = 0.5
    """The spec's Y_OFFSET: a white texel's height as a fraction of the terrain size."""
    quads: Annotated[int, Bounds(ge=1, le=2048)] | None = None
    """Grid quads per side; null (default): one per texel of the height map (at most 2048)."""
    limits: Limits = field(default_factory=Limits)
    """Texture blend limits."""
    noise: Noise = field(default_factory=Noise)
    """Seeded detail added to the height map."""
    # recomputed: the spec's finite-difference normals; flat: every normal (0, 1, 0), the
    # assignment's "before" picture.
    normals: Literal["recomputed", "flat"] = "recomputed"
    """recomputed: the spec's finite-difference normals; flat: (0, 1, 0) everywhere."""


@scene_type
class Sun:
    """The setting sun: a directional light and a disc in the sky."""

    color: Color = (1.0, 0.62, 0.32)
    """Display (sRGB) colour, each channel in [0, 1]."""
    intensity: Annotated[float, Bounds(ge=0, le=100)] = 2.2
    """Light intensity (1: the colour at full strength)."""
    azimuth: Annotated[float, Bounds(ge=-360, le=360)] = 0.0
    """Degrees around +Y from +Z towards +X; the sun is at -Z when 180."""
    elevation: Annotated[float, Bounds(ge=-10, le=90)] = 7.0
    """Degrees above the horizon."""
    distance: Length = 260.0
    """Distance of the drawn disc from the camera, world units."""
    radius: Length = 9.0
    """Radius of the drawn disc, world units."""
    disc_brightness: Annotated[float, Bounds(ge=0, le=100)] = 2.0
    """Brightness of the disc: its light over the sky behind it."""


@scene_type
class Sky:
    """The sky gradient, the ambient light and the haze. Its colours are the dawn sky's (a sun at
    the horizon): a higher sun turns them to a day sky by 60 degrees (frame/sky_colours.py)."""

    zenith: Color = (0.16, 0.20, 0.38)
    """Display colour straight up, each channel in [0, 1]."""
    horizon: Color = (0.95, 0.56, 0.36)
    """Display colour at the horizon, each channel in [0, 1]."""
    glow: Color = (1.0, 0.55, 0.25)
    """Display colour of the glow around the sun, each channel in [0, 1]."""
    ambient: Color = (0.36, 0.42, 0.62)
    """Display colour of the sky's ambient light from above, each channel in [0, 1]."""
    ground: Color = (0.62, 0.40, 0.26)
    """Display colour of the sunlit land's bounce from below (ambient's intensity)."""
    ambient_intensity: Annotated[float, Bounds(ge=0, le=10)] = 0.24
    """Strength of the ambient light."""
    haze: Annotated[float, Bounds(ge=0, le=1)] = 0.006
    """Extinction per world unit."""
    valley_haze: Annotated[float, Bounds(ge=0, le=1)] = 0.01
    """More extinction per world unit at y = 0, thinning upwards."""
    haze_height: Annotated[float, Bounds(ge=MIN_LENGTH, le=1e4)] = 4.0
    """Height where the valley's haze has thinned to 1/e, world units."""
    exposure: Annotated[float, Bounds(gt=0, le=100)] = 1.0
    """Multiplier before tone mapping (a crowd's burner light meters it down: frame/exposure.py)."""


@scene_type
class Look:
    """The picture's costlier parts, one key each so a draft turns off what it does not need
    (what each costs: benchmarks/README.md)."""

    terrain_shadows: bool = True
    """Ridges shadow the land, and the balloons and chimneys low in it (baked once per scene)."""
    balloon_shadows: bool = True
    """Balloons shadow the land and each other (a shadow map each frame)."""
    shadow_map: Annotated[int, Bounds(ge=256, le=8192)] = 2048
    """The balloons' shadow map, texels a side."""
    occlusion: bool = True
    """Valleys and ledges see less of the sky (baked once per scene)."""
    horizon: bool = True
    """The land goes on beyond the height map to the horizon, under the haze."""
    detail: bool = True
    """Rock on cliffs, strata on slopes, the fields' second turned copy and broad patches."""
    chimneys: bool = True
    """Fairy chimneys in clusters (cones, capped columns, mushrooms), and their shadows."""


@scene_type
class Bursts:
    """The burners firing in seeded bursts: a balloon's light and its envelope's inner glow rise
    for a burst, with a pilot glow between (the physics balloons fire when their burner events
    say)."""

    enabled: bool = True
    """false: every burner steady at its intensity all the time."""
    every: PositiveRange = (5.0, 12.0)
    """[low, high] seconds from a burst's start to the next, each balloon a seeded value."""
    length: PositiveRange = (1.5, 3.5)
    """[low, high] seconds a burst lasts, each burst a seeded value (at most 0.7 of the above)."""
    strength: Annotated[float, Bounds(ge=0, le=10)] = 1.5
    """A burst's light at its height, times the burner's intensity."""
    pilot: Annotated[float, Bounds(ge=0, le=10)] = 0.3
    """The light between bursts, times the burner's intensity."""


@scene_type
class Light:
    """The point light each balloon carries at its burner."""

    # None (the default): each light draws a random hue from the seed, with saturation and value
    # from the ranges below. A list of colours: a palette each light picks one from (seeded), e.g.
    # [[1, 0.55, 0.18], [1, 0.7, 0.3]] for an all-warm look.
    colors: Annotated[tuple[Color, ...], Bounds(min_length=1, max_length=MAX_LIST)] | None = None
    """null (default): a seeded hue per light; a list of [r, g, b]: a palette lights pick from."""
    saturation: Annotated[tuple[Unit, Unit], Check(_ordered)] = (0.55, 0.9)
    """[low, high] saturation of the seeded hues, in [0, 1]."""
    value: Annotated[tuple[Unit, Unit], Check(_ordered)] = (0.9, 1.0)
    """[low, high] value (HSV brightness) of the seeded hues, in [0, 1]."""
    intensity: PositiveRange = (1.5, 4.0)
    """[low, high] light intensity, each balloon a seeded value between."""
    # How far a light reaches (its falloff is windowed to exactly 0 there). None (the default):
    # from the picture, where all that the fleet's ranges leave out moves no pixel, even a white
    # one, by half an 8-bit step after tone mapping (renderer/frame/light_reach.py). A number:
    # every light's range.
    range: Annotated[float, Bounds(ge=MIN_LENGTH, le=1e4)] | None = None
    """null (default): as far as the picture can show the lights (8-bit exact); a number: all's."""
    falloff: Annotated[float, Bounds(ge=MIN_LENGTH, le=1e4)] = 6.0
    """Distance where a light has fallen to 1/2, world units."""
    glow: Annotated[float, Bounds(ge=0, le=10)] = 0.12
    """Burner light seen through the fabric."""
    offset: Annotated[float, Bounds(ge=-10, le=10)] = -1.55
    """Burner height relative to the envelope centre, in envelope radii."""
    bursts: Bursts = field(default_factory=Bursts)
    """The burners firing in bursts (the intensity above is each light's base)."""


@scene_type
class Burn:
    """A scripted burner event of the physics balloons."""

    at: Time
    """Start, seconds of scene time."""
    duration: Annotated[float, Bounds(gt=0, le=MAX_TIME)] = 2.0
    """Length, seconds."""
    strength: Annotated[float, Bounds(ge=0, le=50)] = 1.5
    """Extra upward acceleration, units/s²."""


@scene_type
class Physics:
    """Balloons that fly by gravity, buoyancy, wind and scripted burner events."""

    count: Annotated[int, Bounds(ge=0, le=MAX_PHYSICS)] = 1
    """How many of the balloons (the first ones) fly by physics."""
    gravity: Annotated[float, Bounds(ge=0, le=100)] = 9.81
    """Downward acceleration, units/s²."""
    buoyancy: Annotated[float, Bounds(ge=0, le=100)] = 9.55
    """Lift of the warm air, units/s²."""
    drag: Annotated[float, Bounds(ge=0, le=10)] = 0.35
    """Relaxation towards the wind's velocity, 1/s."""
    wind: Annotated[float, Bounds(ge=0, le=50)] = 2.0
    """Typical wind speed, units/s."""
    wind_change: Annotated[float, Bounds(gt=0, le=10)] = 0.08
    """How fast the wind turns, Hz."""
    burner: Annotated[tuple[Burn, ...], Bounds(max_length=MAX_LIST)] = (
        Burn(at=1.0),
        Burn(at=6.0, duration=2.5),
        Burn(at=12.0, duration=3.0),
    )
    """Burner events, each {at, duration, strength}."""
    start: Vec3 | None = None
    """Starting position, world units; default: a seeded point inside the flight volume."""


@scene_type
class Waypoints:
    """Balloons that fly a closed spline through seeded waypoints."""

    every: Annotated[int, Bounds(ge=0, le=MAX_BALLOONS)] = 4
    """Each n-th balloon (after the physics ones) flies waypoints; 0: none."""
    points: Annotated[int, Bounds(ge=3, le=64)] = 6
    """Waypoints per loop."""
    speed: PositiveRange = (1.5, 3.0)
    """[low, high] speed along the path, units per second."""


@scene_type
class Balloons:
    """The fleet: how many, where they circle, their size, textures and lights."""

    count: Annotated[int, Bounds(ge=1, le=MAX_BALLOONS)] = 9
    """Number of balloons."""
    center: tuple[Coord, Coord] = (0.0, 0.0)
    """The common centre C in the XOZ plane, world units (x, z)."""
    height: Range = (22.0, 38.0)
    """[low, high] H, world y of each circle's centre."""
    radius: PositiveRange = (6.0, 32.0)
    """[low, high] R of each circle, world units, each balloon a different one."""
    omega: RateRange = (0.04, 0.12)
    """[low, high] ω, angular speed around the circle, radians per second."""
    bob_amplitude: Annotated[tuple[Coord, Coord], Check(_ordered)] = (0.25, 0.7)
    """[low, high] A of the bob Δy = A·sin(ω_b·t), world units."""
    bob_omega: RateRange = (0.35, 0.8)
    """[low, high] ω_b of the bob, radians per second."""
    size: Annotated[tuple[Length, Length], Check(_ordered)] = (1.7, 2.2)
    """[low, high] envelope radius, world units."""
    stretch: Annotated[float, Bounds(ge=0, le=2)] = 0.55
    """Envelope elongation below the equator."""
    envelope_textures: Annotated[tuple[Asset, ...], Bounds(min_length=5, max_length=MAX_LIST)] = (
        tuple(f"envelope_{i}.png" for i in range(6))
    )
    """Envelope fabric images, each balloon a seeded one (at least 5)."""
    basket_texture: Asset = "basket.png"
    """Basket image."""
    light: Light = field(default_factory=Light)
    """The burner light each balloon carries."""
    waypoints: Waypoints = field(default_factory=Waypoints)
    """Balloons flying waypoint loops."""
    physics: Physics = field(default_factory=Physics)
    """Balloons flying by physics."""


@scene_type
class Scene:
    """A cappa scene: every key optional (defaults shown)."""

    name: Annotated[str, Bounds(max_length=128), Check(_printable)] = "cappadocia"
    """The scene's name (default: the file's stem); the default output is out/<name>.mp4."""
    seed: Annotated[int, Bounds(ge=0, le=2**63 - 1)] = 1
    """Seed of every random choice (balloons, lights, wind, terrain noise)."""
    output: Output = field(default_factory=Output)
    """Frame size, rate, length and encoding."""
    camera: Camera | None = None
    """The camera: fixed, or moving along a path; absent or null: framed automatically."""
    framing: Framing = field(default_factory=Framing)
    """How the automatic camera frames the scene."""
    terrain: Terrain = field(default_factory=Terrain)
    """The ground."""
    sun: Sun = field(default_factory=Sun)
    """The setting sun."""
    sky: Sky = field(default_factory=Sky)
    """The sky and the ambient light."""
    balloons: Balloons = field(default_factory=Balloons)
    """The balloons."""
    look: Look = field(default_factory=Look)
    """Shadows and occlusion: what the picture spends its time on."""

    def problems(self) -> list[tuple[tuple[str | int, ...], str]]:
        """What is wrong across sections, each (the key path to blame, why): checked after every
        section has validated on its own, and said on that key's line."""
        found: list[tuple[tuple[str | int, ...], str]] = []
        camera = self.camera
        if camera and camera.follow and camera.follow.balloon >= self.balloons.count:
            found.append(
                (
                    ("camera", "follow", "balloon"),
                    f"balloon {camera.follow.balloon} does not exist"
                    f" (balloons.count is {self.balloons.count}: 0 to {self.balloons.count - 1})",
                )
            )
        keys = camera.keyframes if camera and camera.keyframes else ()
        for i in range(1, len(keys)):
            if keys[i].time <= keys[i - 1].time:
                found.append(
                    (
                        ("camera", "keyframes", i, "time"),
                        f"{keys[i].time:g} s is not after keyframes[{i - 1}] at"
                        f" {keys[i - 1].time:g} s: keys are in time order, each at its own time",
                    )
                )
        return found

    def frame_time(self, frame: int) -> float:
        """Scene time of a frame: time is an input, never a clock."""
        return self.output.start + frame / self.output.fps
