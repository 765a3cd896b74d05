// A flame gives light and takes none: near white at its foot, orange at its tip, as bright as
// its burst; hazed with distance like everything else in the picture.
#include "common.glsl"
#include "atmosphere.glsl"
in vec3 v_world;
in float v_along;
in float v_level;
out vec4 f_color;
const vec3 FLAME_FOOT = vec3(1.0, 0.7, 0.3);  // linear
const vec3 FLAME_TIP = vec3(1.0, 0.28, 0.03);
const float FLAME_GAIN = 1.8;  // its light at the height of a burst (linear, before exposure)
void main() {
    vec3 color = FLAME_GAIN * v_level * mix(FLAME_FOOT, FLAME_TIP, smoothstep(0.1, 0.9, v_along));
    if (u_pass == PASS_BEAUTY) color = apply_haze(color, v_world);
    f_color = display(color);
}
