// The terrain's light baked once per scene (renderer/frame/bakes.py), at world point P on the terrain:
// x, the sun's visible fraction past the ridges; y, the sky's past the valley walls. Beyond the
// height map (the land out to the horizon) nothing was baked: full sun and sky, a texel's fade.
uniform sampler2D u_terrain_light;
uniform float u_terrain_size;

vec2 baked_terrain_light(vec3 P) {
    vec2 uv = P.xz / u_terrain_size + 0.5;
    vec2 beyond = max(-uv, uv - 1.0);
    float outside = clamp(max(beyond.x, beyond.y) * float(textureSize(u_terrain_light, 0).x),
                          0.0, 1.0);
    return mix(texture(u_terrain_light, uv).rg, vec2(1.0), outside);
}
