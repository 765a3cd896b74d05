"""The exposure a frame is shown at: `sky.exposure`, metered down where the burners outshine the
daylight on the land under the fleet, as a camera's meter would (a crowd of 1,000 lights would
otherwise bleach the land and the envelopes to white).

A pure function of the scene (the fleet's lights at t = 0, each at its bursts' mean), so every
frame, shard and still of a clip is shown at the same exposure and bursts do not flicker it.
The metered light is the irradiance the burners give the ground below each balloon (the exact
inverse-square sum over all lights, times the cosine at the ground), beside the sun's and the
sky's on level ground. Burner light up to HEADROOM times the daylight leaves the exposure as it
is (the bundled scene's nine burners are within it: they glow over the land); beyond, the
exposure falls as (reference / metered)^METERING: nearly in proportion, so the land keeps its
texture, but not quite, so a crowd still reads as bright.
"""

from __future__ import annotations

import functools

import numpy as np

from renderer.frame.burners import burst_scale
from renderer.frame.motion import fleet
from renderer.frame.sky_colours import sky_colours
from renderer.frame.terrain_data import height_field
from renderer.frame.tonemap import srgb_to_linear
from renderer.scene.model import Scene

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709, of linear colours
HEADROOM = 1.25  # burner light up to this times the daylight leaves the exposure as it is
METERING = 0.7  # how fully the exposure follows the light beyond that (1: in proportion)
SAMPLES = 512  # balloons whose ground is metered (an even subset of a larger crowd)


def daylight(scene: Scene) -> float:
    """The luminance of the sun's and the sky's light on level ground (linear)."""
    sun = scene.sun
    direct = float(srgb_to_linear(sun.color) @ LUMINANCE) * sun.intensity
    direct *= max(np.sin(np.radians(sun.elevation)), 0.0)
    return direct + float(np.asarray(sky_colours(scene).ambient) @ LUMINANCE)


def burner_light(scene: Scene) -> float:
    """The mean luminance the burners give the ground below the balloons (linear), each light at
    its bursts' mean (the steady intensity when bursts are off)."""
    f, light = fleet(scene), scene.balloons.light
    bursts = light.bursts
    mean_scale = 1.0
    if bursts.enabled:
        duty = min(float(np.mean(bursts.length)) / float(np.mean(bursts.every)), 1.0)
        mean_scale = float(burst_scale(bursts, duty))
    power = f.light_intensity * (srgb_to_linear(f.light_color) @ LUMINANCE) * mean_scale
    lights = f.positions(0.0)
    picked = lights[:: max(1, len(lights) // SAMPLES)]
    ground = picked.copy()
    ground[:, 1] = height_field(scene.terrain, scene.seed).world_height(picked[:, 0], picked[:, 2])
    offset = lights[None, :, :] - ground[:, None, :]
    d2 = np.maximum((offset**2).sum(-1), 1e-6)
    cosine = np.maximum(offset[..., 1], 0.0) / np.sqrt(d2)
    falloff2 = light.falloff**2
    irradiance = (power[None, :] * falloff2 / (falloff2 + d2) * cosine).sum(1)
    return float(irradiance.mean())


@functools.lru_cache(maxsize=16)
def exposure(scene: Scene) -> float:
    day = daylight(scene)
    reference = (1.0 + HEADROOM) * day
    metered = day + burner_light(scene)
    if metered <= reference or day <= 0.0:
        return scene.sky.exposure
    return float(scene.sky.exposure * (reference / metered) ** METERING)
