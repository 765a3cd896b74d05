#include "common.glsl"
#include "atmosphere.glsl"
#include "dither.glsl"
uniform mat4 u_inverse_view_projection;
#ifdef KEPT_SKY  // a still view's sky, drawn whole once (gl/drawables.py's Sky): its bytes
uniform sampler2D u_kept_sky;
#endif
in vec2 v_ndc;
out vec4 f_color;
void main() {
#ifdef KEPT_SKY
    f_color = texelFetch(u_kept_sky, ivec2(gl_FragCoord.xy), 0);
    return;
#endif
    if (u_pass != PASS_BEAUTY) { f_color = vec4(0.0, 0.0, 0.0, 1.0); return; }
    vec4 far = u_inverse_view_projection * vec4(v_ndc, 1.0, 1.0);
    vec3 dir = normalize(far.xyz / far.w - u_camera_position);
    f_color = dithered(display(sky_color(dir)));
}
