#version 450
#extension GL_GOOGLE_include_directive : require
// MPI generation, primary view: every pixel with colour goes to the plane nearest its depth.
// Also records per pixel the plane of the visible primary surface (-1 where there is none, or
// only a phantom occluder), from which later passes tell which plane pixels are occluded. Marks
// the tiles it fills (the host zeroes the occupancy first).
#include "mpi_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D view_color;
layout(set = 0, binding = 1, rg32f) uniform readonly image2D view_depth;  // metres in r
layout(set = 0, binding = 2, rgba16f) uniform writeonly image2D mpi;  // cleared to 0 before
// The plane in r; RG32F only to be loaded lane by lane (see FocalStackRenderer::frame_for).
layout(set = 0, binding = 3, rg32f) uniform writeonly image2D primary_plane;
layout(set = 0, binding = 4, r32ui) uniform writeonly uimageBuffer occupied;
layout(push_constant) uniform Params {
  ivec2 size;
  int columns;
  int planes;
  float far_D;
  float step_D;
} pc;

void main() {
  // Push constants first (see mpi_common.glsl).
  const ivec2 size = pc.size;
  const int columns = pc.columns, planes = pc.planes;
  const float far_D = pc.far_D, step_D = pc.step_D;
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (!inside(p, size)) return;
  vec4 c = imageLoad(view_color, p);
  float z = imageLoad(view_depth, p).r;
  int plane = -1;
  if (c.a > 0.0 && !isinf(z)) {
    plane = plane_of(z, far_D, step_D, planes);
    imageStore(mpi, atlas_origin(plane, columns, size) + p, c);
    imageStore(occupied, occupancy_index(plane, p, size), uvec4(1u));
  }
  imageStore(primary_plane, p, vec4(float(plane)));
}
