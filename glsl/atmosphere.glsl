// The sunset sky and the haze that fades distant things into it.
#include "common.glsl"
#include "power.glsl"
uniform vec3 u_sky_zenith;    // linear
uniform vec3 u_sky_horizon;   // linear
uniform vec3 u_sky_glow;      // linear, times the sun's intensity
uniform float u_haze;         // extinction per world unit, at every height
uniform float u_valley_haze;  // more extinction at y = 0, thinning upwards (haze in the valley)
uniform float u_haze_height;  // the height over which the valley's haze thins by 1/e
uniform float u_haze_far;     // the far plane: the haze has swallowed everything before it
uniform vec3 u_sun_position;  // the drawn sun: the glow is centred where the camera sees it

// How much of the horizon's colour a view `up` (the sine of its elevation) sees: the air it looks
// through grows as 1 / up towards the horizon. `up` is softened to a hyperbola near 0, so the sky
// has no kink at the mathematical horizon: all of it there and below, falling smoothly upwards.
float horizon_share(float up) {
    float soft_up = 0.5 * (up + sqrt(up * up + 0.0016));
    return 1.0 - exp(-0.1 / soft_up);
}

vec3 sky_color(vec3 dir) {
    vec3 to_sun = normalize(u_sun_position - u_camera_position);
    // Warmer and brighter on the sun's side of the sky.
    float side = 0.5 + 0.5 * dot(normalize(vec3(dir.x, 0.0, dir.z) + 1e-6),
                                 normalize(vec3(to_sun.x, 0.0, to_sun.z) + 1e-6));
    vec3 horizon = u_sky_horizon * mix(0.55, 1.15, side * side);
    vec3 sky = mix(u_sky_zenith, horizon, horizon_share(dir.y));
    float g = max(dot(dir, to_sun), 0.0);
    sky += u_sky_glow *
           (0.12 * whole_power(g, 8) + 0.3 * whole_power(g, 64) + 0.9 * whole_power(g, 900));
    return sky;
}

// The haze's optical depth from the camera to P: a uniform part, and the valley's, whose density
// a·exp(-y / H) integrates along the ray in closed form.
float haze_depth(vec3 P) {
    vec3 ray = P - u_camera_position;
    float dist = length(ray);
    float k = ray.y / u_haze_height;  // how many scale heights the ray climbs
    float climb = abs(k) > 1e-4 ? (1.0 - exp(-k)) / k : 1.0 - 0.5 * k;
    float valley = u_valley_haze * exp(-u_camera_position.y / u_haze_height) * climb;
    return (u_haze + valley) * dist;
}

// The haze at a point: rgb the sky's colour behind it, a the share of the point's own colour kept.
vec4 haze_at(vec3 world_position) {
    vec3 ray = world_position - u_camera_position;
    float dist = length(ray);
    float keep = exp(-haze_depth(world_position));
    keep *= 1.0 - smoothstep(0.6 * u_haze_far, 0.95 * u_haze_far, dist);  // no edge at the far plane
    return vec4(sky_color(ray / dist), keep);
}

vec3 hazed(vec3 color, vec4 haze) {
    return mix(haze.rgb, color, haze.a);
}

vec3 apply_haze(vec3 color, vec3 world_position) {
    return hazed(color, haze_at(world_position));
}
