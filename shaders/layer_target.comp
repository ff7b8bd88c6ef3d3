#version 450
#extension GL_GOOGLE_include_directive : require
// Weighted SART, per frame: the weighted, convolved focal stack of equation 4,
// target_j = sum_i w_ij (J_i * c_ij), for one panel j. Entries j * F + i of the table hold c_ij.
// With `plain` (a second pipeline), also plain SART's (every w_ij = 1) from the same
// convolutions, for the plain iterations that follow the weighted ones: each J_i * c_ij is
// computed once a frame.
#include "layer_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(std430, set = 0, binding = 1) writeonly buffer Target { vec4 target[]; };
layout(std430, set = 0, binding = 4) writeonly buffer PlainTarget { vec4 plain_target[]; };
// Whether to write plain_target too: a constant, so that the pipeline without it has none of
// its code (lavapipe runs both sides of a branch, masked: 10 % of the pass).
layout(constant_id = 0) const bool plain = false;
layout(push_constant) uniform Params {
  ivec2 size;
  int panel;
  int focal_images;
} pc;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  vec4 sum = vec4(0.0), plain_sum = vec4(0.0);
  for (int i = 0; i < pc.focal_images; ++i) {
    const int entry = pc.panel * pc.focal_images + i;
    const float scale = table[entry].scale;
    if (plain) {
      const vec4 convolved = kernel_sum(i, entry, p, pc.size);
      if (scale != 0.0) sum += scale * convolved;
      plain_sum += convolved;
    } else if (scale != 0.0) {
      sum += blurred(i, entry, p, pc.size);
    }
  }
  const int index = (pc.panel * pc.size.y + p.y) * pc.size.x + p.x;
  target[index] = sum;
  if (plain) plain_target[index] = plain_sum;
}
