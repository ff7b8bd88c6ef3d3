#version 450
#extension GL_GOOGLE_include_directive : require
// One (weighted) SART iteration for panel j, equation 4:
// x_j <- clamp(x_j + (target_j - sum_k x_k * c~_kj) / beta_j, 0, max_value), reading all panels
// of the previous iterate from `stacked`. A pipeline serves one panel of one kernel set: the
// kernels c~_kj, k = 0 .. panels - 1, in order (layer_kernels.glsl). An invocation updates two
// neighbouring pixels of a row.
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
  const ivec2 p = ivec2(gl_GlobalInvocationID.xy) * ivec2(2, 1);  // and p + (1, 0)
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  // Written out, not a loop over k: each radius must be a constant where it bounds a loop.
  const int first_1 = (2 * radius_0 + 1) * (2 * radius_0 + 1);
  const int first_2 = first_1 + (2 * radius_1 + 1) * (2 * radius_1 + 1);
  vec4 forward[2] = vec4[](vec4(0.0), vec4(0.0));
  convolved_pair(0, radius_0, 0, p, pc.size, forward[0], forward[1]);
  if (panels > 1) convolved_pair(1, radius_1, first_1, p, pc.size, forward[0], forward[1]);
  if (panels > 2) convolved_pair(2, radius_2, first_2, p, pc.size, forward[0], forward[1]);
  for (int i = 0; i < 2; ++i) {
    const ivec2 q = p + ivec2(i, 0);
    if (q.x >= pc.size.x) break;
    const int index = (pc.panel * pc.size.y + q.y) * pc.size.x + q.x;
    const ivec2 texel = ivec2(q.x, pc.panel * pc.size.y + q.y);
    const vec4 x = imageLoad(stacked, texel) + pc.inv_beta * (target[index] - forward[i]);
    imageStore(next, texel, clamp(x, vec4(0.0), vec4(pc.max_value)));
  }
}
