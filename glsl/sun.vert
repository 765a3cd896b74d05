// The sun's disc in view space: a disc facing the camera (in a plane parallel to the image, so
// a perspective projection keeps it round anywhere in the frame), as wide as the sun's angle
// seen along the view axis. A world sphere off the axis would be stretched by the projection.
#include "common.glsl"
uniform vec3 u_sun_position;
uniform float u_sun_radius;
uniform vec3 u_camera_forward;
in vec3 in_position;  // a unit sphere: flattened onto the disc (both faces are drawn)
void main() {
    vec3 forward = normalize(u_camera_forward);
    vec3 side = abs(forward.y) < 0.999 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 right = normalize(cross(forward, side));
    vec3 up = cross(right, forward);
    vec3 offset = u_sun_position - u_camera_position;
    float scale = u_sun_radius * dot(offset, forward) / length(offset);
    vec3 p = u_sun_position + scale * (in_position.x * right + in_position.y * up);
    gl_Position = u_view_projection * vec4(p, 1.0);
}
