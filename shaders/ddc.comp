#version 450
#extension GL_GOOGLE_include_directive : require
// Depth-dependent convolution (the baseline): every pixel of the single all-in-focus view
// gathers a disk of its own CoC for one focal image.
#include "mpi_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D view_color;
layout(set = 0, binding = 1, r32f) uniform readonly image2D view_depth;
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D focal;
layout(std430, set = 0, binding = 3) readonly buffer Taps { vec4 taps[]; };  // dx, dy, distance
layout(push_constant) uniform Params {
  ivec2 size;
  int focal_columns;
  int focal_image;
  float focus_D;
  float coc_px_per_D;  // CoC diameter in pixels per diopter of defocus
  float near_D;        // object distances are clamped to [far_D, near_D]
  float far_D;
  int tap_count;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  float z = imageLoad(view_depth, p).r;
  float object_D = clamp(isinf(z) ? 0.0 : 1.0 / z, pc.far_D, pc.near_D);
  float radius = 0.5 * pc.coc_px_per_D * abs(object_D - pc.focus_D);
  vec4 sum = vec4(0.0);
  float total = 0.0;
  for (int i = 0; i < pc.tap_count && taps[i].z < radius + 0.5; ++i) {
    float w = disk_weight(radius, taps[i].z);
    ivec2 q = p + ivec2(taps[i].xy);
    if (inside(q, pc.size)) sum += w * imageLoad(view_color, q);
    total += w;
  }
  imageStore(focal, atlas_origin(pc.focal_image, pc.focal_columns, pc.size) + p, sum / total);
}
