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

// The fields seen through a second, turned and rescaled copy where broad noise says: two tilings
// at incommensurate scales and angles, switched between along the noise's wavering edge (not
// blended: two plots half over each other would read as a double exposure), so no repeat of the
// texture lines up at any distance. One fetch, its gradients the chosen copy's.
vec3 fields(vec2 uv, float pick) {
#ifdef DETAIL
    bool turned = pick > 0.5;
    mat2 turn = turned ? 0.73 * mat2(0.8, -0.6, 0.6, 0.8) : mat2(1.0);
    vec2 at = turn * uv + (turned ? vec2(0.37, 0.61) : vec2(0.0));
    return textureGrad(u_texture_low, at, turn * dFdx(uv), turn * dFdy(uv)).rgb;
#else
    return texture(u_texture_low, uv).rgb;
#endif
}

// The tuff's soft strata: the rock texture's own colours read along one of its columns by world
// height (level across the land, as the ash beds were laid), blurred (a coarse mip level) and
// wavering with broad noise, against its mean: a ratio about 1 that bands the rock, exactly 1 for
// a plain texture.
vec3 strata(float y, float waver) {
    vec3 band = textureLod(u_texture_high, vec2(0.31, y * 0.045 + 0.08 * waver), 3.0).rgb;
    return clamp(band / max(u_rock_mean, vec3(1e-3)), 0.7, 1.3);
}

void main() {
    float f = blend_factor(v_height);
    vec3 N = normalize(v_normal);
    if (drew_debug_view(N, f)) return;
    vec2 uv = v_uv * u_texture_repeat;
#ifdef DETAIL  // look.detail
    vec3 broad = texture(u_texture_high, v_uv * 1.7).rgb;  // a few fields wide
    float noise = dot(broad, vec3(1.0)) / dot(u_rock_mean, vec3(1.0));  // about 1
    vec3 low = fields(uv, fract(noise * 3.7));
#else
    vec3 low = texture(u_texture_low, uv).rgb;
#endif
    vec3 high = texture(u_texture_high, uv).rgb;
    vec3 albedo_display = mix(low, high, f);  // the assignment's blend: the base
#ifdef DETAIL
    // Tuff wherever the land is too steep for fields, at any height; strata on slopes and rock.
    float steep = smoothstep(0.85, 0.6, N.y);
    albedo_display = mix(albedo_display, high, steep * (1.0 - f));
    albedo_display *= mix(vec3(1.0), strata(v_world.y, noise - 1.0), max(f, steep));
    // Patches a few fields wide, lighter and darker as the rock texture is at that scale against
    // its mean: the fields' tiling no longer repeats unchanged. A plain texture gives exactly 1.
    albedo_display *= clamp(noise, 0.75, 1.25);
#endif
    finish_surface(SURFACE_TERRAIN, v_world, N, albedo_display, 0.0, 0);
}
