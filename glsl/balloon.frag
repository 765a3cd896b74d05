#include "common.glsl"
#include "atmosphere.glsl"
#include "lighting.glsl"
#ifdef ENVELOPE
uniform sampler2DArray u_envelope_textures;
uniform float u_glow;   // how much of its own burner light shines through the envelope
#else
uniform sampler2D u_basket_texture;
#endif
in vec3 v_world;
in vec3 v_object;
in vec3 v_normal;
in vec2 v_uv;
flat in int v_balloon;
flat in float v_layer;
out vec4 f_color;
void main() {
    vec3 N = normalize(v_normal);
    if (!gl_FrontFacing) N = -N;
    if (u_pass == PASS_NORMALS) { f_color = vec4(N * 0.5 + 0.5, 1.0); return; }
    if (u_pass == PASS_HEIGHT) { f_color = vec4(0.0, 0.0, 0.0, 1.0); return; }
#ifdef ENVELOPE
    vec3 albedo_display = texture(u_envelope_textures, vec3(v_uv, v_layer)).rgb;
    Material m = Material(srgb_to_linear(albedo_display), 0.22, 28);
#else
    vec3 albedo_display = texture(u_basket_texture, v_uv).rgb;
    Material m = Material(srgb_to_linear(albedo_display), 0.05, 8);
#endif
    if (u_pass == PASS_ALBEDO) { f_color = vec4(albedo_display, 1.0); return; }
    vec3 color = shade(v_world, N, m);
#ifdef ENVELOPE
    // The burner's light through the fabric: strongest near the mouth, in the fabric's colour.
    if (u_pass == PASS_BEAUTY || u_pass == PASS_POINTS_ONLY) {
        PointLight own = u_lights[v_balloon];
        float near_mouth = smoothstep(0.2, -1.6, v_object.y);
        color += u_glow * near_mouth * own.color_inv_falloff2.rgb * m.albedo;
    }
#endif
    if (u_pass == PASS_BEAUTY) color = apply_haze(color, v_world);
    f_color = display(color);
}
