#version 450
#extension GL_GOOGLE_include_directive : require
// Concatenated flow A -> C from A -> B and B -> C: f(p) = f_ab(p) + f_bc(p + f_ab(p)), the
// second flow sampled bilinearly with its coordinates clamped to the image.
#include "motion_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(std430, set = 0, binding = 0) readonly buffer FlowAB { vec2 flow_ab[]; };
layout(std430, set = 0, binding = 1) readonly buffer FlowBC { vec2 flow_bc[]; };
layout(std430, set = 0, binding = 2) writeonly buffer FlowAC { vec2 flow_ac[]; };
layout(push_constant) uniform Params { ivec2 size; } pc;

vec2 bc_at(ivec2 q) {
  q = clamp_pixel(q, pc.size);
  return flow_bc[q.y * pc.size.x + q.x];
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  int index = p.y * pc.size.x + p.x;
  vec2 f = flow_ab[index];
  vec2 x = clamp(vec2(p) + f, vec2(0.0), vec2(pc.size - 1));
  ivec2 x0 = ivec2(floor(x));
  vec2 t = x - vec2(x0);
  vec2 top = mix(bc_at(x0), bc_at(x0 + ivec2(1, 0)), t.x);
  vec2 bottom = mix(bc_at(x0 + ivec2(0, 1)), bc_at(x0 + ivec2(1, 1)), t.x);
  flow_ac[index] = f + mix(top, bottom, t.y);
}
