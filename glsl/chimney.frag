// Fairy chimneys shaded as the land is (the sun past the ridges, the balloons and the other
// chimneys, the sky's
// hemisphere, every burner light, the haze): tuff columns, each its own shade, under darker
// caps.
#include "surface_output.glsl"
uniform sampler2D u_texture_high;  // the terrain's rock
in vec3 v_world;
in vec3 v_normal;
in float v_cap;
flat in float v_tuff;
flat in int v_chimney;

void main() {
    vec3 N = normalize(v_normal);
    if (drew_debug_view(N, 0.0)) return;
    // The rock wrapped round the column (world units across, up the height): its strata run level.
    vec2 uv = vec2(v_world.x + v_world.z, 2.0 * v_world.y) / 9.0;
    vec3 rock = texture(u_texture_high, uv).rgb;
    // Tuff from cream to rose and ochre, one shade a chimney; the caps darker, harder rock.
    vec3 tuff = mix(vec3(1.0, 0.93, 0.86), vec3(0.9, 0.72, 0.6), v_tuff);
    vec3 albedo_display = rock * mix(tuff, vec3(0.45, 0.4, 0.37), v_cap);
    finish_surface(SURFACE_CHIMNEY, v_world, N, albedo_display, 0.0, v_chimney);
}
