// Fairy chimneys shaded as the land is (the sun past the ridges and the balloons, the sky's
// hemisphere, every burner light, the haze): tuff columns, each its own shade, under darker caps.
#include "surfaces.glsl"
uniform sampler2D u_texture_high;  // the terrain's rock
in vec3 v_world;
in vec3 v_normal;
in float v_cap;
flat in float v_tuff;
#ifndef DEFERRED  // else the G-buffer's outputs (gbuffer.glsl)
out vec4 f_color;
#endif

void main() {
    vec3 N = normalize(v_normal);
#ifndef DEFERRED  // the debug views are drawn forward
    if (u_pass == PASS_NORMALS) { f_color = vec4(N * 0.5 + 0.5, 1.0); return; }
    if (u_pass == PASS_HEIGHT) { f_color = vec4(0.0, 0.0, 0.0, 1.0); return; }
#endif
    // The rock wrapped round the column (world units across, up the height): its strata run level.
    vec2 uv = vec2(v_world.x + v_world.z, 2.0 * v_world.y) / 9.0;
    vec3 rock = texture(u_texture_high, uv).rgb;
    // Tuff from cream to rose and ochre, one shade a chimney; the caps darker, harder rock.
    vec3 tuff = mix(vec3(1.0, 0.93, 0.86), vec3(0.9, 0.72, 0.6), v_tuff);
    vec3 albedo_display = rock * mix(tuff, vec3(0.45, 0.4, 0.37), v_cap);
#ifdef DEFERRED
    write_surface(SURFACE_CHIMNEY, v_world, N, srgb_to_linear(albedo_display), 0.0, 0);
#else
    if (u_pass == PASS_ALBEDO) { f_color = vec4(albedo_display, 1.0); return; }
    f_color = lit_land(v_world, N, srgb_to_linear(albedo_display));
#endif
}
