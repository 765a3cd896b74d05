// What the other fairy chimneys leave of the sun on a chimney (look.chimneys): the closed form
// the land's bake draws (column_shadow.glsl), evaluated at the chimney's fragment, over that
// chimney's own casters, found once per scene (renderer/frame/chimney_casters.py): most
// chimneys have none, so their fragments fetch one texel. u_chimney_casters (gl/chimney_light.py's
// casters_texture): row 0, per chimney, its list's first texel in row 1 and its length.
#include "common.glsl"
#include "column_shadow.glsl"
uniform sampler2D u_chimney_casters;
uniform float u_sun_angular_radius;

float other_chimneys_sun(vec3 P, int chimney) {
    vec2 span = texelFetch(u_chimney_casters, ivec2(chimney, 0), 0).xy;
    int first = int(span.x), count = int(span.y);
    float left = 1.0;
    for (int i = 0; i < count; ++i) {
        vec4 column = texelFetch(u_chimney_casters, ivec2(first + i, 1), 0);
        left *= column_sun(column, P, -u_sun_direction, u_sun_angular_radius);
    }
    return left;
}
