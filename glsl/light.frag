// The deferred light pass of one kind of surface (LIGHT_PASS, one of SURFACE_*): the pixels of
// that kind in the G-buffer, each shaded once, as the kind's forward program shades.
#include "surfaces.glsl"
uniform sampler2D u_gbuffer_position;
uniform sampler2D u_gbuffer_normal;
uniform sampler2D u_gbuffer_albedo;
out vec4 f_color;

void main() {
    ivec2 pixel = ivec2(gl_FragCoord.xy);
    vec3 P = texelFetch(u_gbuffer_position, pixel, 0).xyz;
    vec4 normal = texelFetch(u_gbuffer_normal, pixel, 0);
    vec4 albedo = texelFetch(u_gbuffer_albedo, pixel, 0);
    f_color = lit_surface(LIGHT_PASS, P, normal.xyz, albedo.rgb, normal.w, int(albedo.w));
}
