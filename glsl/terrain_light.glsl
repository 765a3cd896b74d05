// The terrain's light baked once per scene (renderer/frame/bakes.py). At world point P on the
// terrain: r, the sun's visible fraction past the ridges; g, the sky's past the valley walls
// (each times what the chimneys leave of it, with look.chimneys).
// Above it: b, the height over which the whole sun's disc clears the ridges; a, the height under
// which none of it does. Beyond the height map (the land out to the horizon) nothing was baked:
// full sun and sky, a texel's fade.
#include "common.glsl"
uniform sampler2D u_terrain_light;
uniform float u_terrain_size;
#ifdef CHIMNEY_LIGHT  // look.chimneys: what they take of the sun and sky (gl/chimney_light.py)
uniform sampler2D u_chimney_light;
uniform float u_pixel_spread;  // a pixel's width over its distance from the camera
#endif

// 0 on the map, rising to 1 within a texel beyond its edge.
float beyond_the_map(vec2 uv) {
    vec2 beyond = max(-uv, uv - 1.0);
    return clamp(max(beyond.x, beyond.y) * float(textureSize(u_terrain_light, 0).x), 0.0, 1.0);
}

vec2 baked_terrain_light(vec3 P, vec3 N) {
    vec2 uv = P.xz / u_terrain_size + 0.5;
    vec2 light = texture(u_terrain_light, uv).rg;
#ifdef CHIMNEY_LIGHT
    // The mip level a pixel's footprint on the ground spans: its width at P's distance,
    // stretched by a grazing view. From P, not derivatives: both shading paths agree.
    vec3 to_eye = u_camera_position - P;
    float footprint = length(to_eye) * u_pixel_spread / max(abs(dot(N, normalize(to_eye))), 0.1);
    float texels = footprint * float(textureSize(u_chimney_light, 0).x) / u_terrain_size;
    light *= textureLod(u_chimney_light, uv, log2(max(texels, 1.0))).rg;
#endif
    return mix(light, vec2(1.0), beyond_the_map(uv));
}

// The share of the sky the valley's walls leave the ground under P (not what the chimneys take).
float ground_sky(vec3 P) {
    vec2 uv = P.xz / u_terrain_size + 0.5;
    return mix(texture(u_terrain_light, uv).g, 1.0, beyond_the_map(uv));
}

// The sun's visible fraction past the ridges at any point above the terrain (a balloon): from
// none below the lower shadow height to all above the upper one, through the profile of a disc
// rising over a horizon (bakes.disc_above), the horizon's angle taken linear in height between.
float ridges_shadow(vec3 P) {
    vec2 uv = P.xz / u_terrain_size + 0.5;
    vec2 heights = texture(u_terrain_light, uv).ba;
    float t = clamp(2.0 * (P.y - heights.y) / max(heights.x - heights.y, 1e-3) - 1.0, -1.0, 1.0);
    float seen = 0.5 + (t * sqrt(1.0 - t * t) + asin(t)) / 3.14159265;
    return mix(seen, 1.0, beyond_the_map(uv));
}
