// The deferred path's G-buffer (renderer/gl/canvas.py): with DEFERRED, a lit surface writes what
// shading needs at its pixel instead of its colour, and light.frag shades every pixel once.
// llvmpipe runs the fragment shader on whole 4×4 blocks of pixels, once for every triangle that
// touches a block: the terrain's grid and the balloons' meshes have triangles of a few pixels,
// so shading as they are drawn shades most pixels several times over.
// Each pixel's kind of surface is one of the generated SURFACE_* (renderer/frame/surfaces.py);
// 0 is nothing drawn, the sky.
// The light passes find their pixels by the depth test (llvmpipe skips a block whose pixels all
// fail it before shading; a discard would not spare them): kinds.frag writes each pixel's kind
// as this depth, and the light pass of a kind is a full-screen triangle at it, tested for equal.
#define SURFACE_DEPTH(kind) (float(kind) / 8.0)
#ifdef DEFERRED
layout(location = 0) out vec4 g_position;  // xyz world, w the SURFACE_* kind
layout(location = 1) out vec4 g_normal;    // xyz the unit normal shaded with, w the burner glow
layout(location = 2) out vec4 g_albedo;    // rgb linear albedo, w the balloon's light index
                                           // (the chimney's index on a chimney)

void write_surface(int kind, vec3 P, vec3 N, vec3 albedo, float mouth, int index) {
    g_position = vec4(P, float(kind));
    g_normal = vec4(N, mouth);
    g_albedo = vec4(albedo, float(index));
}
#endif
