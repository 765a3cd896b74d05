// Shadows from the sun. The ridges' shadows are baked once per scene (renderer/frame/bakes.py):
// terrain fragments (TERRAIN_SURFACE) read the sun's visible fraction there, balloons the heights
// the shadow reaches above the ground. Every fragment reads the balloons' shadow map, rendered
// from the sun each frame (renderer/frame/sun_view.py), filtered as the sun's disc would soften
// it: the farther behind its caster a point lies, the wider its penumbra (a blocker search, PCF).
uniform sampler2DShadow u_shadow_map;  // depth compared in hardware, bilinear
uniform sampler2D u_shadow_depths;     // the same depths, read raw for the blocker search
uniform sampler2D u_shadow_casters;    // per cell of the map: the nearest depth a blocker near it has
uniform mat4 u_shadow_matrix;          // world → (u, v, depth) of the map, each in [0, 1]
uniform float u_shadow_texel;          // a texel of the map, world units
uniform float u_shadow_depth;          // world units from depth 0 to depth 1
uniform float u_sun_spread;            // tan of the sun's angular radius
#include "terrain_light.glsl"
#if defined(CHIMNEY_SURFACE) && defined(CHIMNEY_LIGHT)
#include "chimney_shadows.glsl"
#endif

#define SHADOW_TAPS 12
// MAX_PENUMBRA (texels, shared with renderer/frame/sun_view.py): the widest filter, for a caster
// far above the ground.

// Tap i of a Vogel (sunflower) disk of unit radius, turned by `angle`: even cover, no rings.
vec2 vogel(int i, float angle) {
    float r = sqrt((float(i) + 0.5) / float(SHADOW_TAPS));
    float a = float(i) * 2.39996323 + angle;
    return r * vec2(cos(a), sin(a));
}

float balloon_shadow(vec3 P, vec3 N) {
    // Looked up a texel and a half off the surface (normal offset): no surface shadows itself.
    vec3 s = (u_shadow_matrix * vec4(P + N * (1.5 * u_shadow_texel), 1.0)).xyz;
    // Outside the map across the rays, or nearer the sun than every balloon whose bounding
    // sphere comes within the filter's reach (the casters' grid, renderer/frame/sun_view.py):
    // nothing can shadow it, and the searches below would find no blocker. Most of the land is
    // such a point, and one fetch spares it 24.
    bool clear = any(lessThan(s.xy, vec2(0.0))) || any(greaterThan(s.xy, vec2(1.0))) ||
        s.z <= texture(u_shadow_casters, s.xy).r;
    // A loop's count, not a return: llvmpipe runs both sides of a branch under a mask, but leaves
    // a loop once no pixel of its block is still in it.
    int taps = clear ? 0 : SHADOW_TAPS;
    // A per-pixel turn of the disk (interleaved gradient noise): the taps' pattern becomes a
    // fine grain instead of copies of the shadow's edge.
    float angle = 6.2831853 * fract(52.9829189 * fract(dot(gl_FragCoord.xy, vec2(0.06711056,
                                                                               0.00583715))));
    vec2 texel = vec2(1.0 / float(textureSize(u_shadow_map, 0).x));
    // Blocker search within the widest penumbra: the mean depth of what lies towards the sun.
    float blockers = 0.0, found = 0.0;
    for (int i = 0; i < taps; ++i) {
        float d = texture(u_shadow_depths, s.xy + vogel(i, angle) * MAX_PENUMBRA * texel).r;
        float nearer = float(d < s.z);
        blockers += d * nearer;
        found += nearer;
    }
    if (found == 0.0) taps = 0;
    float behind = (s.z - blockers / max(found, 1.0)) * u_shadow_depth;  // world units past them
    float radius = clamp(behind * u_sun_spread / u_shadow_texel, 1.0, MAX_PENUMBRA);
    float lit = 0.0;
    for (int i = 0; i < taps; ++i)
        lit += texture(u_shadow_map, vec3(s.xy + vogel(i, angle) * radius * texel, s.z));
    return taps == 0 ? 1.0 : lit / float(SHADOW_TAPS);
}

// What the land leaves of the sun at a point of the land: x, the ridges' shadow (baked on the
// terrain), y, on a chimney (its index `chimney`) the other chimneys' (1 elsewhere).
vec2 land_sun(vec3 P, vec3 N, int chimney) {
    vec2 seen = vec2(1.0);
#ifdef TERRAIN_SURFACE
    seen.x = baked_terrain_light(P, N).x;
#else
    seen.x = ridges_shadow(P);
#endif
#if defined(CHIMNEY_SURFACE) && defined(CHIMNEY_LIGHT)
    seen.y = other_chimneys_sun(P, chimney);
#endif
    return seen;
}

// sun_visibility of a point of the land whose land_sun is `seen`, in the same operations.
float land_sun_visibility(vec3 P, vec3 N, vec2 seen) {
    float v = 1.0;
#ifdef BALLOON_SHADOWS
    v = balloon_shadow(P, N);
#endif
    v *= seen.x;
#if defined(CHIMNEY_SURFACE) && defined(CHIMNEY_LIGHT)
    v *= seen.y;
#endif
    return v;
}

// How much of the sun reaches P: the ridges' shadow times the balloons', and on a chimney (its
// index `chimney`) the other chimneys'.
float sun_visibility(vec3 P, vec3 N, int chimney) {
    float v = 1.0;
#ifdef BALLOON_SHADOWS  // look.balloon_shadows, in the passes that show the sun
    v = balloon_shadow(P, N);
#endif
#ifdef TERRAIN_SURFACE
    v *= baked_terrain_light(P, N).x;
#else
    v *= ridges_shadow(P);  // balloons low in the valley lose the sun behind the ridges
#endif
#if defined(CHIMNEY_SURFACE) && defined(CHIMNEY_LIGHT)
    v *= other_chimneys_sun(P, chimney);
#endif
    return v;
}
