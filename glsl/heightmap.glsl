// The terrain's displacement and the spec's finite-difference normals, in the vertex shader.
uniform sampler2D u_height_map;  // r: h; g, b: h NORMAL_STEP texels along u and v (gl/textures.py)
uniform float u_y_offset;     // the spec's Y_OFFSET
uniform float u_texel_size;   // 1 / dim of the (square) height map
uniform mat4 u_model;
uniform bool u_flat_normals;  // terrain.normals: flat, every normal (0, 1, 0)

// h at uv and its two neighbours NORMAL_STEP texels along u and along v, in one fetch. Within
// half a texel of the low edges, clamping happens before the shift, not after: there (the first
// row and column of vertices) the neighbours are fetched themselves.
vec3 terrain_heights(vec2 uv) {
    vec3 heights = texture(u_height_map, uv).rgb;
    if (uv.x < 0.5 * u_texel_size)
        heights.g = texture(u_height_map, uv + vec2(float(NORMAL_STEP) * u_texel_size, 0.0)).r;
    if (uv.y < 0.5 * u_texel_size)
        heights.b = texture(u_height_map, uv + vec2(0.0, float(NORMAL_STEP) * u_texel_size)).r;
    return heights;
}

// Object-space position of the plane's vertex at uv, displaced by the height map.
vec3 terrain_position(vec2 uv, float h) {
    return vec3(uv.x - 0.5, u_y_offset * h, uv.y - 0.5);
}

// N = normalize(cross(B_ws, T_ws)) from the neighbours NORMAL_STEP texels along u and along v.
// (terrain.normals: flat leaves it at (0, 1, 0): every point of the land lit alike.)
vec3 terrain_normal(float h, float h_right, float h_up) {
    if (u_flat_normals) return vec3(0.0, 1.0, 0.0);
    float dx = (h_right - h) * u_y_offset;
    float dz = (h_up - h) * u_y_offset;
    vec3 T_os = vec3(u_texel_size, dx, 0.0);
    vec3 B_os = vec3(0.0, dz, u_texel_size);
    vec3 T_ws = (u_model * vec4(T_os, 0.0)).xyz;
    vec3 B_ws = (u_model * vec4(B_os, 0.0)).xyz;
    return normalize(cross(B_ws, T_ws));
}
