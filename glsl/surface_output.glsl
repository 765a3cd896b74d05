// The end of every lit surface's fragment program (terrain.frag, chimney.frag, balloon.frag):
// the debug views drawn forward, then the surface recorded in the G-buffer (DEFERRED) for
// light.frag to shade once per pixel, or shaded as it is drawn.
#include "surfaces.glsl"
#ifndef DEFERRED  // else the G-buffer's outputs (gbuffer.glsl)
out vec4 f_color;
#endif

// PASS_NORMALS and PASS_HEIGHT (the terrain's blend factor, black elsewhere): true where one of
// them wrote the pixel, so main returns before fetching any texture.
bool drew_debug_view(vec3 N, float height) {
#ifndef DEFERRED  // the debug views are drawn forward
    if (u_pass == PASS_NORMALS) { f_color = vec4(N * 0.5 + 0.5, 1.0); return true; }
    if (u_pass == PASS_HEIGHT) { f_color = vec4(vec3(height), 1.0); return true; }
#endif
    return false;
}

// A surface of `kind` (SURFACE_*) at P: its albedo as the textures give it (display values),
// `mouth` for the balloons' own burner (0 elsewhere), `index` the balloon's light or the
// chimney's index (0 on the ground).
void finish_surface(int kind, vec3 P, vec3 N, vec3 albedo_display, float mouth, int index) {
#ifdef DEFERRED
    write_surface(kind, P, N, srgb_to_linear(albedo_display), mouth, index);
#else
    if (u_pass == PASS_ALBEDO) { f_color = vec4(albedo_display, 1.0); return; }
    f_color = lit_surface(kind, P, N, srgb_to_linear(albedo_display), mouth, index);
#endif
}
