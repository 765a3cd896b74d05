#include "surfaces.glsl"
#ifdef ENVELOPE
uniform sampler2DArray u_envelope_textures;
#else
uniform sampler2D u_basket_texture;
#endif
in vec3 v_world;
in vec3 v_object;
in vec3 v_normal;
in vec2 v_uv;
flat in int v_balloon;
flat in float v_layer;
#ifndef DEFERRED  // else the G-buffer's outputs (gbuffer.glsl)
out vec4 f_color;
#endif
void main() {
    vec3 N = normalize(v_normal);
    if (!gl_FrontFacing) N = -N;
#ifndef DEFERRED  // the debug views are drawn forward
    if (u_pass == PASS_NORMALS) { f_color = vec4(N * 0.5 + 0.5, 1.0); return; }
    if (u_pass == PASS_HEIGHT) { f_color = vec4(0.0, 0.0, 0.0, 1.0); return; }
#endif
#ifdef ENVELOPE
    vec3 albedo_display = texture(u_envelope_textures, vec3(v_uv, v_layer)).rgb;
    float mouth = smoothstep(0.2, -1.6, v_object.y);  // where the burner's glow shows through
    int kind = SURFACE_ENVELOPE;
#else
    vec3 albedo_display = texture(u_basket_texture, v_uv).rgb;
    float mouth = 0.0;
    int kind = SURFACE_BASKET;
#endif
#ifdef DEFERRED
    write_surface(kind, v_world, N, srgb_to_linear(albedo_display), mouth, v_balloon);
#else
    if (u_pass == PASS_ALBEDO) { f_color = vec4(albedo_display, 1.0); return; }
    f_color = lit_balloon(v_world, N, srgb_to_linear(albedo_display), mouth, v_balloon);
#endif
}
