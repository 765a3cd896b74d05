// What one fairy chimney takes from the light of the ground around it (look.chimneys), drawn once
// per scene into a texture over the terrain's uv by multiplying (renderer/gl/chimney_light.py):
// r, the share of the sun's disc it leaves each point; g, the share of the sky. A chimney is a
// column (its silhouette's mean radius) up to its top. Seen from a point on the ground it is a
// band of the sky from the horizon up to its top: it hides the disc's share inside the band's
// width times its share below the top (the disc taken as separable: its penumbra's profile
// across and up), and fills its width's share of the circle of the sky (asin(r/d)/π) times its
// height's share of the cosine-weighted sky (sin² of its top's elevation). A height field cannot
// hold them: a column two texels wide would hide the whole disc along its shadow's length, where
// a thin one hides only a sliver once it stands further off than its width over the disc's.
#include "common.glsl"
#include "heightmap.glsl"
#define PI 3.14159265
uniform vec3 u_towards_sun;
uniform float u_sun_angular_radius;
uniform float u_terrain_size;
flat in vec4 v_chimney;  // x, z: the column's axis; y: its top; w: its radius
flat in int v_shadow;    // 1: the share of the sun, 0: of the sky
in vec2 v_xz;
out vec4 f_color;

// The share of the sun's disc (centred at 0) that lies below t: its penumbra's profile.
float disc_below(float t) {
    float x = clamp(t / u_sun_angular_radius, -1.0, 1.0);
    return 0.5 + (x * sqrt(1.0 - x * x) + asin(x)) / PI;
}

void main() {
    vec2 uv = v_xz / u_terrain_size + 0.5;
    float y = (u_model * vec4(terrain_position(uv, texture(u_height_map, uv).r), 1.0)).y;
    vec4 c = v_chimney;
    vec2 q = c.xy - v_xz;
    if (v_shadow == 1) {
        float level = length(u_towards_sun.xz);
        vec2 towards = u_towards_sun.xz / max(level, 1e-9);
        float elevation = atan(u_towards_sun.y, level);
        float ahead = dot(q, towards), aside = q.y * towards.x - q.x * towards.y;
        float far = max(ahead, c.w);
        float centre = atan(aside, far), half_width = atan(c.w, far);
        float across = disc_below(centre + half_width) - disc_below(centre - half_width);
        float below = disc_below(atan(c.z - y, far) - elevation);
        f_color = vec4(1.0 - float(ahead > c.w && level > 1e-9) * across * below, 1.0, 1.0, 1.0);
    } else {
        float d = max(length(q), c.w);
        float rise = sin(atan(max(c.z - y, 0.0), d));
        f_color = vec4(1.0, 1.0 - asin(c.w / d) / PI * rise * rise, 1.0, 1.0);
    }
}
