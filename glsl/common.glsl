// Uniforms every pass shares, the debug-pass switch, and colour handling.
uniform mat4 u_view_projection;
uniform vec3 u_camera_position;
uniform vec3 u_sun_direction;   // incident L: from the sun towards the scene
uniform vec3 u_sun_color;       // linear, times intensity
uniform vec3 u_ambient;         // the sky's light from above: linear, times intensity
uniform float u_exposure;
uniform int u_pass;             // one of PASS_* (generated from PASSES in gl/shaders.py)

vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), c));
}

vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}

// ACES filmic curve (Narkowicz fit): bright lights roll off instead of clipping to white.
vec3 tonemap(vec3 c) {
    c *= u_exposure;
    return clamp((c * (2.51 * c + 0.03)) / (c * (2.43 * c + 0.59) + 0.14), 0.0, 1.0);
}

vec4 display(vec3 hdr) {
    return vec4(linear_to_srgb(tonemap(hdr)), 1.0);
}
