// What one fairy chimney takes from the light of the ground around it (look.chimneys), drawn once
// per scene into a texture over the terrain's uv by multiplying (renderer/gl/chimney_light.py):
// r, the share of the sun's disc it leaves each point (column_shadow.glsl); g, the share of the
// sky: as a column up to its top, it fills its width's share of the circle of the sky
// (asin(r/d)/π) times its height's share of the cosine-weighted sky (sin² of its top's
// elevation). A height field cannot hold them: a column two texels wide would hide the whole
// disc along its shadow's length, where a thin one hides only a sliver once it stands further
// off than its width over the disc's.
#include "common.glsl"
#include "heightmap.glsl"
#include "column_shadow.glsl"
uniform vec3 u_towards_sun;
uniform float u_sun_angular_radius;
uniform float u_terrain_size;
flat in vec4 v_chimney;  // x, z: the column's axis; y: its top; w: its radius
flat in int v_shadow;    // 1: the share of the sun, 0: of the sky
in vec2 v_xz;
out vec4 f_color;

void main() {
    vec2 uv = v_xz / u_terrain_size + 0.5;
    float y = (u_model * vec4(terrain_position(uv, texture(u_height_map, uv).r), 1.0)).y;
    vec4 c = v_chimney;
    if (v_shadow == 1) {
        float sun = column_sun(c, vec3(v_xz.x, y, v_xz.y), u_towards_sun, u_sun_angular_radius);
        f_color = vec4(sun, 1.0, 1.0, 1.0);
    } else {
        float d = max(length(c.xy - v_xz), c.w);
        float rise = sin(atan(max(c.z - y, 0.0), d));
        f_color = vec4(1.0, 1.0 - asin(c.w / d) / PI * rise * rise, 1.0, 1.0);
    }
}
