// One chimney's reach on the ground (renderer/gl/chimney_light.py's `reach`), in the terrain's
// uv. Instances below u_chimney_count draw its shadow: the strip along the sun's direction across
// the ground outside which it hides none of the disc; the rest, each chimney again, the square
// outside which it hides too little of the sky to show.
#include "common.glsl"
in vec2 in_corner;   // (0|1, 0|1): which corner of the rectangle
in vec4 in_chimney;  // per chimney: x, z of its axis, y of its top, its radius
in vec3 in_reach;    // per chimney: its shadow's length and half-width, the sky's radius
uniform vec3 u_towards_sun;
uniform float u_terrain_size;
uniform int u_chimney_count;
flat out vec4 v_chimney;
flat out int v_shadow;  // 1: the sun's part, 0: the sky's
out vec2 v_xz;
void main() {
    float level = length(u_towards_sun.xz);
    vec2 along = level > 1e-9 ? -u_towards_sun.xz / level : vec2(1.0, 0.0);  // the shadow's way
    vec2 side = vec2(-along.y, along.x);
    v_shadow = int(gl_InstanceID < u_chimney_count);
    float r = in_chimney.w, sky = in_reach.z;
    vec2 lo = v_shadow == 1 ? vec2(-r, -in_reach.y) : vec2(-sky);
    vec2 hi = v_shadow == 1 ? vec2(in_reach.x, in_reach.y) : vec2(sky);
    vec2 k = mix(lo, hi, in_corner);
    v_chimney = in_chimney;
    v_xz = in_chimney.xy + along * k.x + side * k.y;
    gl_Position = vec4(2.0 * v_xz / u_terrain_size, 0.0, 1.0);  // uv 0..1 → clip -1..1
}
