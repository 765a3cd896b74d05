// The burners' flames: one instanced draw of a small sphere drawn out into a tongue of flame,
// rising from the burner above the basket into the envelope's mouth while its balloon bursts.
#include "common.glsl"
in vec3 in_position;
in vec4 in_flame;   // per instance: xyz the flame's foot (the burner), w its height
in vec2 in_shape;   // per instance: its width at the widest, how far into its burst (0 to 1)
out vec3 v_world;
out float v_along;  // 0 at the foot, 1 at the tip
out float v_level;
void main() {
    float along = 0.5 * (in_position.y + 1.0);
    // Widest a quarter of the way up, drawn to a point at the tip.
    float width = in_shape.x * (1.0 - smoothstep(0.25, 1.0, along)) * smoothstep(-0.15, 0.25, along);
    v_world = in_flame.xyz + vec3(in_position.x * width, along * in_flame.w, in_position.z * width);
    v_along = along;
    v_level = in_shape.y;
    gl_Position = u_view_projection * vec4(v_world, 1.0);
}
