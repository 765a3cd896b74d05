// The land beyond the height map, out to the horizon: spokes from each of the terrain's edge
// vertices outwards, on which the height turns from the edge's (exactly the terrain vertex's,
// so there is no seam) to a plain of low rolling hills at the edge's mean height.
#include "common.glsl"
#include "heightmap.glsl"
in vec2 in_uv;          // the terrain's edge vertex the spoke starts at (the grid's own uv)
in float in_distance;   // world units along the spoke
uniform float u_plain_height;  // h units: the mean height along the terrain's edge
uniform float u_hills;         // h units: the plain's rolling, either way
uniform float u_ring_blend;    // world units from the edge to the plain
out vec3 v_world;
out vec3 v_normal;
out vec2 v_uv;
out float v_height;

uint mix_bits(uint h) {
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    return h ^ (h >> 16);
}

// Value noise in [-1, 1] on an integer lattice, smooth (quintic) between its points.
float lattice_noise(vec2 p) {
    vec2 cell = floor(p), f = p - cell;
    vec2 w = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    ivec2 c = ivec2(cell);
    float n[4];
    for (int i = 0; i < 4; ++i) {
        ivec2 q = c + ivec2(i & 1, i >> 1);
        n[i] = float(mix_bits(uint(q.x) * 0x9e3779b9u ^ mix_bits(uint(q.y))) & 0xffffu) / 32767.5;
    }
    return mix(mix(n[0], n[1], w.x), mix(n[2], n[3], w.x), w.y) - 1.0;
}

// The plain's height (h units) at world xz.
float plain(vec2 xz) {
    vec2 p = xz / (0.35 * u_model[0][0]);  // hills a third of the terrain's width apart
    return u_plain_height + u_hills * (0.7 * lattice_noise(p) + 0.3 * lattice_noise(2.7 * p));
}

void main() {
    vec3 heights = terrain_heights(in_uv);
    vec3 edge = (u_model * vec4(terrain_position(in_uv, 0.0), 1.0)).xyz;
    vec2 xz = edge.xz + normalize(edge.xz) * in_distance;
    float w = smoothstep(0.0, u_ring_blend, in_distance);
    float h = mix(heights.r, plain(xz), w);
    // The edge's normal (the terrain's own) turning into the plain's, by finite differences.
    float e = 2.0 * u_texel_size * u_model[0][0];
    float scale = u_model[1][1] * u_y_offset;
    vec3 plain_normal = normalize(vec3((plain(xz) - plain(xz + vec2(e, 0.0))) * scale, e,
                                       (plain(xz) - plain(xz + vec2(0.0, e))) * scale));
    if (u_flat_normals) plain_normal = vec3(0.0, 1.0, 0.0);  // terrain.normals: flat, here too
    vec3 edge_normal = terrain_normal(heights.r, heights.g, heights.b);
    v_normal = w > 0.0 ? normalize(mix(edge_normal, plain_normal, w)) : edge_normal;
    // As the terrain places its vertices (the same bits at the edge), moved out along the spoke.
    v_world = (u_model * vec4(terrain_position(in_uv, h), 1.0)).xyz;
    v_world.xz = xz;
    v_uv = xz / u_model[0][0] + 0.5;
    v_height = h;
    gl_Position = u_view_projection * vec4(v_world, 1.0);
}
