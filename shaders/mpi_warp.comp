#version 450
#extension GL_GOOGLE_include_directive : require
// MPI generation, one secondary view: fills a plane pixel only where it is still empty and
// occluded (the primary surface at that pixel is on a nearer plane). Gathered per plane: a
// point on plane k seen by the primary at pixel p appears in the secondary view at
// p + shift_px_per_D * D_k, and is taken when the secondary pixel there lies on plane k.
#include "mpi_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D view_color;
layout(set = 0, binding = 1, r32f) uniform readonly image2D view_depth;
layout(set = 0, binding = 2, rgba32f) uniform image2D mpi;
layout(set = 0, binding = 3, r32f) uniform readonly image2D primary_plane;
layout(push_constant) uniform Params {
  ivec2 size;
  int columns;
  int planes;
  float far_D;
  float step_D;
  vec2 shift_px_per_D;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  int front = int(imageLoad(primary_plane, p).r);
  for (int plane = 0; plane < front; ++plane) {
    ivec2 target = atlas_origin(plane, pc.columns, pc.size) + p;
    if (imageLoad(mpi, target).a > 0.0) continue;
    float plane_D = pc.far_D + float(plane) * pc.step_D;
    ivec2 q = ivec2(floor(vec2(p) + 0.5 + pc.shift_px_per_D * plane_D));
    if (!inside(q, pc.size)) continue;
    vec4 c = imageLoad(view_color, q);
    float z = imageLoad(view_depth, q).r;
    if (c.a > 0.0 && !isinf(z) && plane_of(z, pc.far_D, pc.step_D, pc.planes) == plane)
      imageStore(mpi, target, c);
  }
}
