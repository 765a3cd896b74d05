// Light from the sky: a hemisphere (the sky's colour from above, the sunlit ground's bounce from
// below), dimmed on the terrain by the share of the sky its valley walls hide (baked), and on the
// chimneys by the share they hide from the ground they stand on.
#include "common.glsl"
#include "terrain_light.glsl"
uniform vec3 u_ground_bounce;  // linear, times the ambient intensity

vec3 sky_light(vec3 P, vec3 N) {
    vec3 light = mix(u_ground_bounce, u_ambient, 0.5 + 0.5 * N.y);
#ifdef TERRAIN_SURFACE
    light *= baked_terrain_light(P, N).y;
#elif defined(CHIMNEY_SURFACE)
    light *= ground_sky(P);  // a chimney sees about the sky its foot does
#endif
    return light;
}
