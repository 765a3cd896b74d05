#include "common.glsl"
#include "heightmap.glsl"
in vec2 in_uv;
out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
out float v_height;
void main() {
    vec3 heights = terrain_heights(in_uv);
    float h = heights.r;
    vec4 world = u_model * vec4(terrain_position(in_uv, h), 1.0);
    v_world = world.xyz;
    v_normal = terrain_normal(h, heights.g, heights.b);
    v_uv = in_uv;
    v_height = h;
    gl_Position = u_view_projection * world;
}
