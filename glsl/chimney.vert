// The fairy chimneys: one instanced draw of the unit chimney (renderer/frame/chimneys.py), each
// scaled by its height and foot radius and turned by its yaw.
#include "common.glsl"
in vec3 in_position;
in vec3 in_normal;
in float in_cap;
in vec4 in_base;   // per chimney: xyz the foot's centre, w its height
in vec2 in_shape;  // per chimney: the foot's radius, yaw (radians)
out vec3 v_world;
out vec3 v_normal;
out float v_cap;
flat out float v_tuff;  // 0..1: which of the tuff's shades this chimney is, from its yaw
void main() {
    float c = cos(in_shape.y), s = sin(in_shape.y);
    mat3 yaw = mat3(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c);
    vec3 scale = vec3(in_shape.x, in_base.w, in_shape.x);
    v_world = in_base.xyz + yaw * (in_position * scale);
    v_normal = yaw * (in_normal / scale);  // a scale's inverse transpose
    v_cap = in_cap;
    v_tuff = fract(in_shape.y * 7.31);  // the yaw is uniform over the circle (chimneys.py)
    gl_Position = u_view_projection * vec4(v_world, 1.0);
}
