#version 450
#extension GL_GOOGLE_include_directive : require
// One PatchMatch step with jump-flooding propagation (paper section 4.2): for every pixel of A,
// the integer offset into B whose patch (SSD over (2r+1)^2 luma samples, or over every
// stride-th row and column of them, edges clamped) is closest, chosen among the pixel's current
// offset, the offsets of its four neighbours `jump` pixels away, and one random candidate
// within `search` pixels of the best. Offsets are clamped so that p + offset stays inside B.
// mode 1 (init): every offset starts at zero; mode 3 (init from a coarser level): at the
// integer offsets in flow_in. mode 2 (subpixel): the integer offset is refined by one
// Lucas-Kanade step over every sample of the patch (at most one pixel; none where the patch has
// no texture to lock onto).
#include "motion_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
// Luma in storage images, not buffers: llvmpipe loads a buffer element lane by lane in a loop
// with a branch per lane, an image texel with one gather (1.5x faster per flow on lavapipe).
layout(set = 0, binding = 0, r32f) uniform readonly image2D luma_a;
layout(set = 0, binding = 1, r32f) uniform readonly image2D luma_b;
layout(std430, set = 0, binding = 2) readonly buffer FlowIn { vec2 flow_in[]; };
layout(std430, set = 0, binding = 3) readonly buffer CostIn { float cost_in[]; };
layout(std430, set = 0, binding = 4) writeonly buffer FlowOut { vec2 flow_out[]; };
layout(std430, set = 0, binding = 5) writeonly buffer CostOut { float cost_out[]; };
layout(push_constant) uniform Params {
  ivec2 size;
  int radius;
  int stride;  // of the search's patch samples: rows and columns -radius, -radius + stride, ...
  int jump;
  int search;
  int step;
  uint seed;
  int mode;
} pc;

float patch_cost(ivec2 p, ivec2 offset) {
  float sum = 0.0;
  for (int dy = -pc.radius; dy <= pc.radius; dy += pc.stride)
    for (int dx = -pc.radius; dx <= pc.radius; dx += pc.stride) {
      ivec2 a = clamp_pixel(p + ivec2(dx, dy), pc.size);
      ivec2 b = clamp_pixel(p + offset + ivec2(dx, dy), pc.size);
      float d = imageLoad(luma_a, a).x - imageLoad(luma_b, b).x;
      sum += d * d;
    }
  return sum;
}

ivec2 inside(ivec2 p, ivec2 offset) {
  return clamp_pixel(p + offset, pc.size) - p;
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  int index = p.y * pc.size.x + p.x;
  if (pc.mode == 1 || pc.mode == 3) {
    ivec2 start = pc.mode == 1 ? ivec2(0) : inside(p, ivec2(flow_in[index]));
    flow_out[index] = vec2(start);
    cost_out[index] = patch_cost(p, start);
    return;
  }
  ivec2 best = ivec2(flow_in[index]);
  float best_cost = cost_in[index];
  if (pc.mode == 2) {
    // One Gauss-Newton (Lucas-Kanade) step over the patch: the sub-pixel shift d minimising
    // sum (B(q + o + d) - A(q))^2, linearised with B's central-difference gradient.
    float hxx = 0.0, hxy = 0.0, hyy = 0.0, bx = 0.0, by = 0.0;
    for (int dy = -pc.radius; dy <= pc.radius; ++dy)
      for (int dx = -pc.radius; dx <= pc.radius; ++dx) {
        ivec2 a = clamp_pixel(p + ivec2(dx, dy), pc.size);
        ivec2 q = p + best + ivec2(dx, dy);
        ivec2 c = clamp_pixel(q, pc.size);
        ivec2 l = clamp_pixel(q - ivec2(1, 0), pc.size), r = clamp_pixel(q + ivec2(1, 0), pc.size);
        ivec2 u = clamp_pixel(q - ivec2(0, 1), pc.size), d = clamp_pixel(q + ivec2(0, 1), pc.size);
        float gx = 0.5 * (imageLoad(luma_b, r).x - imageLoad(luma_b, l).x);
        float gy = 0.5 * (imageLoad(luma_b, d).x - imageLoad(luma_b, u).x);
        float e = imageLoad(luma_b, c).x - imageLoad(luma_a, a).x;
        hxx += gx * gx;
        hxy += gx * gy;
        hyy += gy * gy;
        bx += gx * e;
        by += gy * e;
      }
    float det = hxx * hyy - hxy * hxy;
    vec2 shift = vec2(0.0);
    if (det > 1e-8 * max(hxx + hyy, 1e-12) * max(hxx + hyy, 1e-12))
      shift = clamp(-vec2(hyy * bx - hxy * by, hxx * by - hxy * bx) / det, vec2(-1.0), vec2(1.0));
    flow_out[index] = vec2(best) + shift;
    cost_out[index] = best_cost;
    return;
  }
  // Jump flooding: the neighbours' offsets, tried here (left, right, up, down).
  for (int n = 0; n < 4; ++n) {
    ivec2 d = n == 0 ? ivec2(-pc.jump, 0) : n == 1 ? ivec2(pc.jump, 0)
            : n == 2 ? ivec2(0, -pc.jump) : ivec2(0, pc.jump);
    ivec2 q = p + d;
    if (q.x < 0 || q.y < 0 || q.x >= pc.size.x || q.y >= pc.size.y) continue;
    ivec2 candidate = inside(p, ivec2(flow_in[q.y * pc.size.x + q.x]));
    if (candidate == best) continue;
    float c = patch_cost(p, candidate);
    if (c < best_cost) {
      best_cost = c;
      best = candidate;
    }
  }
  // Random search around the best.
  vec2 r = vec2(motion_random(p, pc.step, 0, pc.seed), motion_random(p, pc.step, 1, pc.seed));
  ivec2 candidate = inside(p, best + ivec2(roundEven(r * float(pc.search))));
  if (candidate != best) {
    float c = patch_cost(p, candidate);
    if (c < best_cost) {
      best_cost = c;
      best = candidate;
    }
  }
  flow_out[index] = vec2(best);
  cost_out[index] = best_cost;
}
