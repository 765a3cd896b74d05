#include "common.glsl"
uniform vec3 u_sun_position;
uniform float u_sun_radius;
in vec3 in_position;
void main() {
    gl_Position = u_view_projection * vec4(u_sun_position + u_sun_radius * in_position, 1.0);
}
