// The sunset sky and the haze that fades distant things into it.
#include "common.glsl"
#include "power.glsl"
uniform vec3 u_sky_zenith;    // linear
uniform vec3 u_sky_horizon;   // linear
uniform vec3 u_sky_glow;      // linear, times the sun's intensity
uniform float u_haze;         // extinction per world unit
uniform vec3 u_sun_position;  // the drawn sun: the glow is centred where the camera sees it

vec3 sky_color(vec3 dir) {
    vec3 to_sun = normalize(u_sun_position - u_camera_position);
    float up = dir.y;
    // Warmer and brighter on the sun's side of the sky.
    float side = 0.5 + 0.5 * dot(normalize(vec3(dir.x, 0.0, dir.z) + 1e-6),
                                 normalize(vec3(to_sun.x, 0.0, to_sun.z) + 1e-6));
    vec3 horizon = u_sky_horizon * mix(0.55, 1.15, side * side);
    vec3 sky = mix(horizon, u_sky_zenith, pow(clamp(up, 0.0, 1.0), 0.45));
    sky = mix(sky, horizon * 0.7, clamp(-up * 6.0, 0.0, 1.0));  // below the horizon: dusk haze
    float g = max(dot(dir, to_sun), 0.0);
    sky += u_sky_glow *
           (0.12 * whole_power(g, 8) + 0.3 * whole_power(g, 64) + 0.9 * whole_power(g, 900));
    return sky;
}

vec3 apply_haze(vec3 color, vec3 world_position) {
    vec3 ray = world_position - u_camera_position;
    float dist = length(ray);
    float keep = exp(-u_haze * dist);
    return mix(sky_color(ray / dist), color, keep);
}
