// The fairy chimneys: one instanced draw of the unit chimney (renderer/frame/chimneys.py), each
// scaled by its height and foot radius, turned by its yaw, and reshaped to its kind: 0 a tuff
// cone (the whole profile a straight taper to a point, no cap), 1 a column under its cap (the
// mesh as it is), 2 a mushroom (a slender stem under a broad cap).
#include "common.glsl"
in vec3 in_position;
in vec3 in_normal;
in float in_cap;
in vec4 in_base;   // per chimney: xyz the foot's centre, w its height
in vec3 in_shape;  // per chimney: the foot's radius, yaw (radians), kind
out vec3 v_world;
out vec3 v_normal;
out float v_cap;
flat out float v_tuff;  // 0..1: which of the tuff's shades this chimney is, from its yaw
flat out int v_chimney;  // which chimney: its casters' list (chimney_shadows.glsl)
const float FOOT_Y = -0.25, TOP_Y = 1.13;  // the mesh's sunk foot and its dome's top
const float CONE_FOOT = 1.8;               // a cone's radius at the sunk foot: broad, as tuff cones are

void main() {
    vec3 p = in_position, n = in_normal;
    float cap = in_cap;
    int kind = int(in_shape.z + 0.5);
    if (kind == 0) {
        // r = CONE_FOOT·(1 - t) up the height: its outward normal is (1, CONE_FOOT / span).
        float span = TOP_Y - FOOT_Y, t = (p.y - FOOT_Y) / span;
        float len_xz = length(p.xz);
        vec2 around = len_xz > 1e-6 ? p.xz / len_xz : vec2(1.0, 0.0);
        p.xz = around * CONE_FOOT * (1.0 - t);
        n = normalize(vec3(around.x, CONE_FOOT / span, around.y));
        cap = 0.0;
    } else if (kind == 2) {
        // Radii scaled by k per band: the normal's radial part by 1 / k (inverse transpose).
        float k = cap > 0.5 ? 1.4 : 0.55;
        p.xz *= k;
        n.xz /= k;
    }
    float c = cos(in_shape.y), s = sin(in_shape.y);
    mat3 yaw = mat3(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c);
    vec3 scale = vec3(in_shape.x, in_base.w, in_shape.x);
    v_world = in_base.xyz + yaw * (p * scale);
    v_normal = yaw * (n / scale);  // a scale's inverse transpose
    v_cap = cap;
    v_chimney = gl_InstanceID;
    v_tuff = fract(in_shape.y * 7.31);  // the yaw is uniform over the circle (chimneys.py)
    gl_Position = u_view_projection * vec4(v_world, 1.0);
}
