// Phong shading of a surface point: ambient, the sun, and the balloons' point lights.
// Point lights are culled per cluster (screen tile × log-depth slice) on the CPU
// (renderer/frame/lights.py): a fragment loops over its own cluster's list only.
#include "common.glsl"

struct PointLight {
    vec4 position_inv_range2;   // xyz world position, w: 1 / range² (no light beyond the range)
    vec4 color_inv_falloff2;    // rgb linear colour times intensity, w: 1 / falloff²
};

// The light table (renderer/gl/light_table.py): a uniform block where it fits, as llvmpipe reads
// one at about 0.6 of a storage buffer's cost and these reads are most of a light's; else storage.
#ifdef LIGHT_BLOCK_ROWS
layout(std140, binding = 1) uniform Lights { PointLight u_lights[LIGHT_BLOCK_ROWS]; };
#else
layout(std430, binding = 1) readonly buffer Lights { PointLight u_lights[]; };
#endif
// (offset, count) per cluster, then (offset, count) of the lights every fragment sees, then ids
layout(std430, binding = 2) readonly buffer Clusters { uint u_tiles[]; };
uniform int u_tile_size;
uniform int u_tiles_x;
uniform int u_tiles_y;
uniform int u_slices;
uniform float u_cluster_near;
uniform float u_slice_scale;  // slices / log(far / near)
uniform vec3 u_camera_forward;
// The box around every point light, and the longest light's range: a fragment farther than that
// from the box is out of every light's range, where each adds exactly 0.
uniform vec3 u_lights_lo;
uniform vec3 u_lights_hi;
uniform float u_lights_reach;

#include "phong.glsl"
#include "shadows.glsl"
#include "sky_light.glsl"

// One point light's colour at P, times its (diffuse, specular) terms: the material is applied
// once to the sums, not once per light.
void add_point_light(uint id, vec3 P, vec3 N, vec3 V, Material m, inout vec3 diffuse,
                     inout vec3 specular) {
    PointLight light = u_lights[id];
    vec3 ray = P - light.position_inv_range2.xyz;
    float dist2 = max(dot(ray, ray), 1e-8);
    float a = attenuation(dist2, light.position_inv_range2.w, light.color_inv_falloff2.w);
    vec2 terms = a * phong_terms(N, V, ray * inversesqrt(dist2), m);
    diffuse += light.color_inv_falloff2.rgb * terms.x;
    specular += light.color_inv_falloff2.rgb * terms.y;
}

vec3 point_lights(vec3 P, vec3 N, vec3 V, Material m) {
    ivec2 tile = min(ivec2(gl_FragCoord.xy) / u_tile_size, ivec2(u_tiles_x, u_tiles_y) - 1);
    float depth = dot(P - u_camera_position, u_camera_forward);
    int slice = clamp(int(floor(log(max(depth, 1e-6) / u_cluster_near) * u_slice_scale)), 0,
                      u_slices - 1);
    uint header = uint((slice * u_tiles_y + tile.y) * u_tiles_x + tile.x) * 2u;
    uint everywhere = uint(u_tiles_x * u_tiles_y * u_slices) * 2u;
    vec3 diffuse = vec3(0.0), specular = vec3(0.0);
    uint first = u_tiles[header], count = u_tiles[header + 1u];
    for (uint i = 0u; i < count; ++i)
        add_point_light(u_tiles[first + i], P, N, V, m, diffuse, specular);
    // The lights every fragment reads: the light table's first rows (no ids to read).
    count = u_tiles[everywhere + 1u];
    // The shared lights reach all the terrain and the balloons, not the land beyond (the horizon
    // ring): there the loop is skipped whole (llvmpipe skips a loop no pixel of its block runs,
    // while a branch inside it costs both sides).
    vec3 gap = max(max(u_lights_lo - P, P - u_lights_hi), 0.0);
    if (dot(gap, gap) >= u_lights_reach * u_lights_reach) count = 0u;
    for (uint i = 0u; i < count; ++i)
        add_point_light(i, P, N, V, m, diffuse, specular);
    return m.albedo * diffuse + m.specular * specular;
}

// The whole lighting of a surface point, as the current pass wants it (linear HDR); `chimney`:
// which chimney P is on, for the other chimneys' shadows (unread on other surfaces).
vec3 shade(vec3 P, vec3 N, Material m, int chimney) {
    vec3 V = normalize(u_camera_position - P);
    vec3 color = vec3(0.0);
    if (u_pass == PASS_BEAUTY) color += sky_light(P, N) * m.albedo;
    if (u_pass == PASS_BEAUTY || u_pass == PASS_SUN_ONLY)
        color += sun_visibility(P, N, chimney) * phong(N, V, u_sun_direction, u_sun_color, m);
    if (u_pass == PASS_BEAUTY || u_pass == PASS_POINTS_ONLY) color += point_lights(P, N, V, m);
    return color;
}

// A point of the land's light that no balloon changes while the camera holds still: the sky's,
// the sun's before the balloons' shadows, and what the land leaves of the sun. shade_land adds
// the balloons' shadow and lights to it, in shade's operations: the deferred light passes keep
// it per pixel for a still view (gl/drawables.py's Lighting) and read it back exactly (float32).
struct StillLight {
    vec3 sky;   // the sky's light times the albedo
    vec3 sun;   // the sun's Phong terms in its colour, unshadowed
    vec2 seen;  // land_sun (shadows.glsl)
};

StillLight still_light(vec3 P, vec3 N, vec3 V, Material m, int chimney) {
    StillLight s = StillLight(vec3(0.0), vec3(0.0), vec2(1.0));
    if (u_pass == PASS_BEAUTY) s.sky = sky_light(P, N) * m.albedo;
    if (u_pass == PASS_BEAUTY || u_pass == PASS_SUN_ONLY) {
        s.sun = phong(N, V, u_sun_direction, u_sun_color, m);
        s.seen = land_sun(P, N, chimney);
    }
    return s;
}

vec3 shade_land(StillLight s, vec3 P, vec3 N, vec3 V, Material m) {
    vec3 color = vec3(0.0);
    if (u_pass == PASS_BEAUTY) color += s.sky;
    if (u_pass == PASS_BEAUTY || u_pass == PASS_SUN_ONLY)
        color += land_sun_visibility(P, N, s.seen) * s.sun;
    if (u_pass == PASS_BEAUTY || u_pass == PASS_POINTS_ONLY) color += point_lights(P, N, V, m);
    return color;
}
