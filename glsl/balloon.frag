#include "surface_output.glsl"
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
void main() {
    vec3 N = normalize(v_normal);
    if (!gl_FrontFacing) N = -N;
    if (drew_debug_view(N, 0.0)) return;
#ifdef ENVELOPE
    vec3 albedo_display = texture(u_envelope_textures, vec3(v_uv, v_layer)).rgb;
    float mouth = smoothstep(0.2, -1.6, v_object.y);  // where the burner's glow shows through
    int kind = SURFACE_ENVELOPE;
#else
    vec3 albedo_display = texture(u_basket_texture, v_uv).rgb;
    float mouth = 0.0;
    int kind = SURFACE_BASKET;
#endif
    finish_surface(kind, v_world, N, albedo_display, mouth, v_balloon);
}
