// Each kind of lit surface's colour from a point, its normal and its albedo (linear): shared by
// the forward programs, which shade as they draw, and by the deferred light pass (light.frag),
// which shades the G-buffer (gbuffer.glsl) once per pixel, so the two paths shade alike.
#include "common.glsl"
#include "atmosphere.glsl"
#include "lighting.glsl"
#include "dither.glsl"
#include "gbuffer.glsl"

// The land (the terrain, the land beyond it, the chimneys): dull, dithered in the picture.
// `chimney`: which chimney P is on (a chimney's fragment).
Material land_material(vec3 albedo) {
#ifdef CHIMNEY_SURFACE
    return Material(albedo, SURFACE_CHIMNEY_SPECULAR, SURFACE_CHIMNEY_SHININESS);
#else
    return Material(albedo, SURFACE_TERRAIN_SPECULAR, SURFACE_TERRAIN_SHININESS);
#endif
}

// The land's colour from its still light and haze (haze_at; read only in the picture).
vec4 land_colour(StillLight s, vec4 haze, vec3 P, vec3 N, vec3 V, Material m) {
    vec3 color = shade_land(s, P, N, V, m);
    if (u_pass == PASS_BEAUTY) return dithered(display(hazed(color, haze)));
    return display(color);
}

vec4 land_haze(vec3 P) {
    return u_pass == PASS_BEAUTY ? haze_at(P) : vec4(0.0);
}

vec4 lit_land(vec3 P, vec3 N, vec3 albedo, int chimney) {
    Material m = land_material(albedo);
    vec3 V = normalize(u_camera_position - P);
    return land_colour(still_light(P, N, V, m, chimney), land_haze(P), P, N, V, m);
}

#ifdef ENVELOPE
uniform float u_glow;   // how much of its own burner light shines through the envelope
#endif

// The balloons: glossy envelopes, lit through the fabric by their own burner (`mouth`: 1 at the
// mouth, 0 above its glow), and baskets and rigging. `balloon`: the balloon's light.
vec4 lit_balloon(vec3 P, vec3 N, vec3 albedo, float mouth, int balloon) {
#ifdef ENVELOPE
    Material m = Material(albedo, SURFACE_ENVELOPE_SPECULAR, SURFACE_ENVELOPE_SHININESS);
#else
    Material m = Material(albedo, SURFACE_BASKET_SPECULAR, SURFACE_BASKET_SHININESS);
#endif
    vec3 color = shade(P, N, m, 0);
#ifdef ENVELOPE
    // The burner's light through the fabric: strongest near the mouth, in the fabric's colour.
    if (u_pass == PASS_BEAUTY || u_pass == PASS_POINTS_ONLY)
        color += u_glow * mouth * u_lights[balloon].color_inv_falloff2.rgb * m.albedo;
#endif
    if (u_pass == PASS_BEAUTY) color = apply_haze(color, P);
    return display(color);
}

// Any kind of surface (SURFACE_*): the land's shading or the balloons'. `index`: the balloon's
// light on a balloon, the chimney's index on a chimney.
vec4 lit_surface(int kind, vec3 P, vec3 N, vec3 albedo, float mouth, int index) {
    if (kind == SURFACE_TERRAIN || kind == SURFACE_CHIMNEY) return lit_land(P, N, albedo, index);
    return lit_balloon(P, N, albedo, mouth, index);
}
