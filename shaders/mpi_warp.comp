#version 450
#extension GL_GOOGLE_include_directive : require
// MPI generation, one secondary view: each secondary pixel with colour is carried to the
// primary view along the disparity of its plane (a point on plane k seen by the secondary view
// at q is seen by the primary at q - shift_px_per_D * D_k, rounded to the nearest pixel) and
// fills that plane pixel only where it is still empty and occluded (the primary surface there
// is on a nearer plane). For one plane the shift is the same for every pixel, so no two
// secondary pixels land on the same plane pixel: the scatter has no races. Marks the tiles it
// fills.
#include "mpi_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D view_color;
layout(set = 0, binding = 1, rg32f) uniform readonly image2D view_depth;  // metres in r
layout(set = 0, binding = 2, rgba16f) uniform image2D mpi;
layout(set = 0, binding = 3, rg32f) uniform readonly image2D primary_plane;  // in r
layout(set = 0, binding = 4, r32ui) uniform writeonly uimageBuffer occupied;
layout(push_constant) uniform Params {
  ivec2 size;
  int columns;
  int planes;
  float far_D;
  float step_D;
  vec2 shift_px_per_D;
} pc;

void main() {
  // Push constants first (see mpi_common.glsl).
  const ivec2 size = pc.size;
  const int columns = pc.columns, planes = pc.planes;
  const float far_D = pc.far_D, step_D = pc.step_D;
  const vec2 shift = pc.shift_px_per_D;
  ivec2 q = ivec2(gl_GlobalInvocationID.xy);
  if (!inside(q, size)) return;
  vec4 c = imageLoad(view_color, q);
  float z = imageLoad(view_depth, q).r;
  if (c.a <= 0.0 || isinf(z)) return;
  int plane = plane_of(z, far_D, step_D, planes);
  float plane_D = far_D + float(plane) * step_D;
  ivec2 p = ivec2(floor(vec2(q) + 0.5 - shift * plane_D));
  if (!inside(p, size) || int(imageLoad(primary_plane, p).r) <= plane) return;
  ivec2 target = atlas_origin(plane, columns, size) + p;
  if (imageLoad(mpi, target).a == 0.0) {
    imageStore(mpi, target, c);
    imageStore(occupied, occupancy_index(plane, p, size), uvec4(1u));
  }
}
