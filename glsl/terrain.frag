#include "surface_output.glsl"
uniform sampler2D u_texture_low;   // below LOW_LIMIT
uniform sampler2D u_texture_high;  // above HIGH_LIMIT
uniform float u_low_limit;
uniform float u_high_limit;
uniform float u_texture_repeat;
uniform vec3 u_rock_mean;          // the rock texture's mean colour (its last mip level)
in vec3 v_world;
in vec3 v_normal;
in vec2 v_uv;
in float v_height;

// f(height) = (height - LOW_LIMIT) / (HIGH_LIMIT - LOW_LIMIT), clamped to the two textures.
float blend_factor(float height) {
    return clamp((height - u_low_limit) / (u_high_limit - u_low_limit), 0.0, 1.0);
}

void main() {
    float f = blend_factor(v_height);
    vec3 N = normalize(v_normal);
    if (drew_debug_view(N, f)) return;
    vec2 uv = v_uv * u_texture_repeat;
    vec3 low = texture(u_texture_low, uv).rgb;
    vec3 high = texture(u_texture_high, uv).rgb;
    vec3 albedo_display = mix(low, high, f);
#ifdef DETAIL  // look.detail
    // Rock wherever the land is too steep for fields, at any height.
    albedo_display = mix(albedo_display, high, smoothstep(0.85, 0.6, N.y) * (1.0 - f));
    // Patches a few fields wide, lighter and darker as the rock texture is at that scale against
    // its mean: the fields' tiling no longer repeats unchanged. A plain texture gives exactly 1.
    vec3 broad = texture(u_texture_high, v_uv * 1.7).rgb;
    albedo_display *= clamp(dot(broad, vec3(1.0)) / dot(u_rock_mean, vec3(1.0)), 0.75, 1.25);
#endif
    finish_surface(SURFACE_TERRAIN, v_world, N, albedo_display, 0.0, 0);
}
