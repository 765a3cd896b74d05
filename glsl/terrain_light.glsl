// The terrain's light baked once per scene (renderer/bakes.py), at world point P on the terrain:
// x, the sun's visible fraction past the ridges; y, the sky's past the valley walls.
uniform sampler2D u_terrain_light;
uniform float u_terrain_size;

vec2 baked_terrain_light(vec3 P) {
    return texture(u_terrain_light, P.xz / u_terrain_size + 0.5).rg;
}
