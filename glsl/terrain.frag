#include "common.glsl"
#include "atmosphere.glsl"
#include "lighting.glsl"
uniform sampler2D u_texture_low;   // below LOW_LIMIT
uniform sampler2D u_texture_high;  // above HIGH_LIMIT
uniform float u_low_limit;
uniform float u_high_limit;
uniform float u_texture_repeat;
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in float v_height;
out vec4 f_color;

// f(height) = (height - LOW_LIMIT) / (HIGH_LIMIT - LOW_LIMIT), clamped to the two textures.
float blend_factor(float height) {
    return clamp((height - u_low_limit) / (u_high_limit - u_low_limit), 0.0, 1.0);
}

void main() {
    float f = blend_factor(v_height);
    vec3 N = normalize(v_normal);
    if (u_pass == PASS_NORMALS) { f_color = vec4(N * 0.5 + 0.5, 1.0); return; }
    if (u_pass == PASS_HEIGHT) { f_color = vec4(vec3(f), 1.0); return; }
    vec2 uv = v_uv * u_texture_repeat;
    vec3 low = texture(u_texture_low, uv).rgb;
    vec3 high = texture(u_texture_high, uv).rgb;
    vec3 albedo_display = mix(low, high, f);
    if (u_pass == PASS_ALBEDO) { f_color = vec4(albedo_display, 1.0); return; }
    Material m = Material(srgb_to_linear(albedo_display), 0.04, 12);
    vec3 color = shade(v_world, N, m);
    if (u_pass == PASS_BEAUTY) color = apply_haze(color, v_world);
    f_color = display(color);
}
