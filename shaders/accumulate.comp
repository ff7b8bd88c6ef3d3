#version 450
#extension GL_GOOGLE_include_directive : require
// Accumulation buffer: adds weight x one aperture view into its focal image, in an RGBA32F
// atlas of its own (the ground truth sums some 750 views of about 1/750 each, which half floats,
// the focal atlas's format, would round away).
#include "mpi_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D view_color;
layout(set = 0, binding = 1, rgba32f) uniform image2D accumulation;
layout(push_constant) uniform Params {
  ivec2 size;
  int focal_columns;
  int focal_image;
  float weight;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  ivec2 q = atlas_origin(pc.focal_image, pc.focal_columns, pc.size) + p;
  imageStore(accumulation, q, imageLoad(accumulation, q) + pc.weight * imageLoad(view_color, p));
}
