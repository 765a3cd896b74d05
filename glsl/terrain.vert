#include "common.glsl"
#include "heightmap.glsl"
in vec2 in_uv;
out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
out float v_height;
void main() {
    vec3 heights = texture(u_height_map, in_uv).rgb;  // h and its two neighbours, in one fetch
    // Within half a texel of the low edges, clamping happens before the shift, not after: there
    // (the first row and column of vertices) fetch the neighbours themselves.
    if (in_uv.x < 0.5 * u_texel_size)
        heights.g = texture(u_height_map, in_uv + vec2(float(NORMAL_STEP) * u_texel_size, 0.0)).r;
    if (in_uv.y < 0.5 * u_texel_size)
        heights.b = texture(u_height_map, in_uv + vec2(0.0, float(NORMAL_STEP) * u_texel_size)).r;
    float h = heights.r;
    vec4 world = u_model * vec4(terrain_position(in_uv, h), 1.0);
    v_world = world.xyz;
    v_normal = terrain_normal(h, heights.g, heights.b);
    v_uv = in_uv;
    v_height = h;
    gl_Position = u_view_projection * world;
}
