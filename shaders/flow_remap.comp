#version 450
#extension GL_GOOGLE_include_directive : require
// An earlier image remapped into the current one's geometry along the flow: out(p) = src(p +
// f(p)), bilinear, so the blur it was captured with is kept. Where p + f(p) falls outside the
// image the sample is clamped to the border and alpha says so (0, else 1).
#include "motion_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(std430, set = 0, binding = 0) readonly buffer Source { vec4 source[]; };
layout(std430, set = 0, binding = 1) readonly buffer Flow { vec2 flow[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Result { vec4 result[]; };
layout(push_constant) uniform Params { ivec2 size; } pc;

vec4 at(ivec2 q) {
  q = clamp_pixel(q, pc.size);
  return source[q.y * pc.size.x + q.x];
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  int index = p.y * pc.size.x + p.x;
  vec2 target = vec2(p) + flow[index];
  bool outside = any(lessThan(target, vec2(-0.5))) || any(greaterThan(target, vec2(pc.size) - 0.5));
  vec2 x = clamp(target, vec2(0.0), vec2(pc.size - 1));
  ivec2 x0 = ivec2(floor(x));
  vec2 t = x - vec2(x0);
  vec4 top = mix(at(x0), at(x0 + ivec2(1, 0)), t.x);
  vec4 bottom = mix(at(x0 + ivec2(0, 1)), at(x0 + ivec2(1, 1)), t.x);
  vec4 v = mix(top, bottom, t.y);
  result[index] = vec4(v.rgb, outside ? 0.0 : 1.0);
}
