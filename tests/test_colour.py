"""Colour in GLSL against numpy: sRGB decoding and encoding, the tone map, the sky's colour."""

from __future__ import annotations

import numpy as np

from renderer.frame.camera import direction_from_angles

COLOUR = """
#include "atmosphere.glsl"
in vec3 in_a;
in vec3 in_b;
out vec4 v_out;
void main() {
#if defined(DECODE)
    v_out = vec4(srgb_to_linear(in_a), 0.0);
#elif defined(ENCODE)
    v_out = vec4(linear_to_srgb(in_a), 0.0);
#elif defined(DISPLAY)
    v_out = display(in_a);
#else
    v_out = vec4(sky_color(normalize(in_a)), 0.0);
#endif
}
"""


def srgb_decode(c):
    """IEC 61966-2-1, written out here rather than imported from the renderer."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def srgb_encode(c):
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c < 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


def aces(c):
    """Narkowicz's fit of the ACES filmic curve."""
    return np.clip(c * (2.51 * c + 0.03) / (c * (2.43 * c + 0.59) + 0.14), 0.0, 1.0)


def test_srgb_decoding_and_encoding_in_glsl_match_the_standard(glsl_probe):
    values = np.linspace(0.0, 1.0, 301)  # both sides of each curve's linear toe
    rows = np.c_[values, values[::-1], np.full_like(values, 0.04045)]
    decoded = glsl_probe(COLOUR, rows, defines={"DECODE": None})[:, :3]
    assert np.allclose(decoded, srgb_decode(rows), atol=2e-6)
    encoded = glsl_probe(COLOUR, rows, defines={"ENCODE": None})[:, :3]
    assert np.allclose(encoded, srgb_encode(rows), atol=2e-6)
    # Out of range linear values are clamped, not folded.
    out = glsl_probe(COLOUR, [[-0.5, 1.5, 40.0]], defines={"ENCODE": None})[0, :3]
    assert np.allclose(out, [0.0, 1.0, 1.0])
    # ... and the renderer's numpy twin (the lights use it for their reach) agrees.
    from renderer.frame.tonemap import srgb_to_linear

    assert np.allclose(srgb_to_linear(rows), srgb_decode(rows))


def test_display_is_exposure_then_aces_then_srgb(glsl_probe):
    hdr = np.geomspace(1e-4, 50.0, 240).reshape(-1, 3)
    for exposure in (0.6, 1.0, 1.7):
        got = glsl_probe(COLOUR, hdr, {"u_exposure": exposure}, {"DISPLAY": None})
        expected = srgb_encode(aces(hdr * exposure))
        assert np.allclose(got[:, :3], expected, atol=3e-6), exposure
        assert np.all(got[:, 3] == 1.0)
    # The numpy curve the lights use to decide what the picture can show is this one.
    from renderer.frame.tonemap import display

    assert np.allclose(display(hdr, 1.7), srgb_encode(aces(hdr * 1.7)))


def numpy_sky(dirs, camera, sun, zenith, horizon, glow):
    """The sky of atmosphere.glsl: zenith to horizon by the air a view looks through, warmer on
    the sun's side, and the sun's glow."""
    dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    to_sun = (sun - camera) / np.linalg.norm(sun - camera)

    def flat(v):
        v = v * [1.0, 0.0, 1.0] + 1e-6
        return v / np.linalg.norm(v, axis=-1, keepdims=True)

    side = 0.5 + 0.5 * (flat(dirs) @ flat(to_sun))
    warm = horizon * (0.55 + 0.6 * side**2)[:, None]
    up = dirs[:, 1]
    soft_up = 0.5 * (up + np.sqrt(up * up + 0.0016))
    share = (1.0 - np.exp(-0.1 / soft_up))[:, None]
    sky = zenith + (warm - zenith) * share
    g = np.maximum(dirs @ to_sun, 0.0)[:, None]
    return sky + glow * (0.12 * g**8 + 0.3 * g**64 + 0.9 * g**900)


def test_the_sky_colour_matches_numpy_over_the_whole_dome(glsl_probe):
    camera = np.array([3.0, 30.0, -5.0])
    sun = camera + 400 * direction_from_angles(20.0, 4.5)
    colours = {
        "u_sky_zenith": np.array([0.03, 0.04, 0.12]),
        "u_sky_horizon": np.array([0.9, 0.3, 0.1]),
        "u_sky_glow": np.array([2.0, 0.7, 0.15]),
    }
    azimuths, elevations = np.meshgrid(np.linspace(-180, 180, 37), np.linspace(-10, 85, 20))
    dirs = np.array(
        [
            direction_from_angles(a, e)
            for a, e in zip(azimuths.ravel(), elevations.ravel(), strict=True)
        ]
    )
    towards_sun = np.array([direction_from_angles(20.0 + d, 4.5) for d in (0.0, 0.3, 1.0, 10.0)])
    dirs = np.r_[dirs, towards_sun]  # the glow's sharp core, where g^900 matters
    uniforms = {
        "u_camera_position": tuple(camera),
        "u_sun_position": tuple(sun),
        **{k: tuple(v) for k, v in colours.items()},
    }
    got = glsl_probe(COLOUR, dirs, uniforms)[:, :3]
    expected = numpy_sky(dirs, camera, sun, *colours.values())
    assert np.allclose(got, expected, rtol=2e-4, atol=2e-5)
    assert expected[-4].sum() > 2 * expected[-1].sum()  # the core is there, and compared
