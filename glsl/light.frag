// The deferred light pass of one kind of surface (LIGHT_PASS, one of SURFACE_*): the pixels of
// that kind in the G-buffer, each shaded once, as the kind's forward program shades.
// A kind of land has two more (gl/drawables.py's Lighting): with KEEP_STILL_LIGHT, the pass
// that records its pixels' still light and haze (lighting.glsl's StillLight) for a still view;
// with STILL_LIGHT, the light pass that reads them back instead of working them out.
#include "surfaces.glsl"
uniform sampler2D u_gbuffer_position;
uniform sampler2D u_gbuffer_normal;
uniform sampler2D u_gbuffer_albedo;
#if defined(KEEP_STILL_LIGHT) || defined(STILL_LIGHT)
uniform sampler2D u_still_sky;   // rgb StillLight.sky, a seen.x
uniform sampler2D u_still_sun;   // rgb StillLight.sun, a seen.y
uniform sampler2D u_still_haze;  // haze_at
#endif
#ifdef KEEP_STILL_LIGHT
layout(location = 0) out vec4 f_sky;
layout(location = 1) out vec4 f_sun;
layout(location = 2) out vec4 f_haze;
#else
out vec4 f_color;
#endif

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec4 position = texelFetch(u_gbuffer_position, pixel, 0);
    vec3 P = position.xyz;
    vec4 normal = texelFetch(u_gbuffer_normal, pixel, 0);
    vec4 albedo = texelFetch(u_gbuffer_albedo, pixel, 0);
#if defined(KEEP_STILL_LIGHT) || defined(STILL_LIGHT)
    Material m = land_material(albedo.rgb);
    vec3 V = normalize(u_camera_position - P);
#endif
#ifdef KEEP_STILL_LIGHT  // drawn over every pixel: those of other kinds are left as they are
    if (int(position.w) != LIGHT_PASS) discard;
    StillLight s = still_light(P, normal.xyz, V, m, int(albedo.w));
    f_sky = vec4(s.sky, s.seen.x);
    f_sun = vec4(s.sun, s.seen.y);
    f_haze = land_haze(P);
#elif defined(STILL_LIGHT)
    vec4 sky = texelFetch(u_still_sky, pixel, 0), sun = texelFetch(u_still_sun, pixel, 0);
    StillLight s = StillLight(sky.rgb, sun.rgb, vec2(sky.a, sun.a));
    f_color = land_colour(s, texelFetch(u_still_haze, pixel, 0), P, normal.xyz, V, m);
#else
    f_color = lit_surface(LIGHT_PASS, P, normal.xyz, albedo.rgb, normal.w, int(albedo.w));
#endif
}
