// One instanced draw for all envelopes (ENVELOPE defined) and one for all baskets and rigging.
#include "common.glsl"
#include "envelope.glsl"
in vec3 in_position;
#ifndef ENVELOPE
in vec3 in_normal;
#endif
in vec2 in_uv;
in vec4 in_placement;   // per instance: xyz envelope centre, w envelope radius
in vec3 in_look;        // per instance: yaw (radians), envelope texture layer, light index
out vec3 v_world;
out vec3 v_object;
out vec3 v_normal;
out vec2 v_uv;
flat out int v_balloon;
flat out float v_layer;
void main() {
#ifdef ENVELOPE
    vec3 p = deform_envelope(in_position);
    vec3 n = deform_envelope_normal(in_position, in_position);
#else
    vec3 p = in_position;
    vec3 n = in_normal;
#endif
    float c = cos(in_look.x), s = sin(in_look.x);
    mat3 yaw = mat3(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c);
    v_world = in_placement.xyz + yaw * (p * in_placement.w);
    v_object = p;
    v_normal = yaw * n;
    v_uv = in_uv;
    v_balloon = int(in_look.z);
    v_layer = in_look.y;
    gl_Position = u_view_projection * vec4(v_world, 1.0);
}
