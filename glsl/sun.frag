// The sun: a sphere of one uniform colour.
#include "common.glsl"
uniform vec3 u_sun_display;    // its colour as given (display values)
uniform float u_sun_disc_gain; // how bright the disc is against the sky, linear
out vec4 f_color;
void main() {
    vec3 linear = srgb_to_linear(u_sun_display);
    if (u_pass == PASS_ALBEDO) f_color = vec4(u_sun_display, 1.0);
    else if (u_pass == PASS_BEAUTY) f_color = display(linear * u_sun_disc_gain);
    else if (u_pass == PASS_SUN_ONLY) f_color = display(u_sun_color);
    else f_color = vec4(0.0, 0.0, 0.0, 1.0);
}
