#version 450
#extension GL_GOOGLE_include_directive : require
// One (weighted) SART iteration for panel j, equation 4:
// x_j <- clamp(x_j + (target_j - sum_k x_k * c~_kj) / beta_j, 0, max_value), reading all panels
// of the previous iterate from `stacked`. A pipeline serves one panel of one kernel set: the
// kernels c~_kj, k = 0 .. panels - 1, in order (layer_kernels.glsl).
#include "layer_kernels.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D next;  // stacked likewise
layout(std430, set = 0, binding = 2) readonly buffer Target { vec4 target[]; };
layout(constant_id = 1) const int panels = 1;
layout(constant_id = 2) const int radius_0 = 0;  // of c~_0j
layout(constant_id = 3) const int radius_1 = 0;
layout(constant_id = 4) const int radius_2 = 0;
layout(push_constant) uniform Params {
  ivec2 size;
  int panel;
  float inv_beta;
  float max_value;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  // Written out, not a loop over k: each radius must be a constant where it bounds a loop.
  const int first_1 = (2 * radius_0 + 1) * (2 * radius_0 + 1);
  const int first_2 = first_1 + (2 * radius_1 + 1) * (2 * radius_1 + 1);
  vec4 forward = convolved(0, radius_0, 0, p, pc.size);
  if (panels > 1) forward += convolved(1, radius_1, first_1, p, pc.size);
  if (panels > 2) forward += convolved(2, radius_2, first_2, p, pc.size);
  int index = (pc.panel * pc.size.y + p.y) * pc.size.x + p.x;
  ivec2 texel = ivec2(p.x, pc.panel * pc.size.y + p.y);
  vec4 x = imageLoad(stacked, texel) + pc.inv_beta * (target[index] - forward);
  imageStore(next, texel, clamp(x, vec4(0.0), vec4(pc.max_value)));
}
