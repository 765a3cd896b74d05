// The sun: a disc of one colour, the sun's light on top of the sky behind it (its glow's
// brightest), so the disc is always brighter than its glow.
#include "common.glsl"
#include "atmosphere.glsl"
uniform vec3 u_sun_display;    // its colour as given (display values)
uniform float u_sun_disc_gain; // the disc's own light over the sky: times the sun's light
out vec4 f_color;
void main() {
    if (u_pass == PASS_ALBEDO) f_color = vec4(u_sun_display, 1.0);
    else if (u_pass == PASS_BEAUTY) {
        vec3 centre = normalize(u_sun_position - u_camera_position);
        f_color = display(sky_color(centre) + u_sun_disc_gain * u_sun_color);
    }
    else if (u_pass == PASS_SUN_ONLY) f_color = display(u_sun_color);
    else f_color = vec4(0.0, 0.0, 0.0, 1.0);
}
