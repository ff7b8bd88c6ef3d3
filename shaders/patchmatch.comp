#version 450
#extension GL_GOOGLE_include_directive : require
// One PatchMatch step with jump-flooding propagation (paper section 4.2): for every pixel of A,
// the integer offset into B whose patch (SSD over (2r+1)^2 luma samples, or over every
// stride-th row and column of them, edges clamped) is closest, chosen among the pixel's current
// offset, the offsets of its four neighbours `jump` pixels away, and one random candidate
// within `search` pixels of the best. Offsets are clamped so that p + offset stays inside B.
// Other passes: init_at_zero, every offset starts at zero; init_from_flow (from a coarser
// level), at the integer offsets in flow_in; subpixel, the integer offset is refined by one
// Lucas-Kanade step over every sample of the patch (at most one pixel; none where the patch has
// no texture to lock onto).
#include "motion_common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
// Luma in storage images, not buffers: llvmpipe loads a buffer element lane by lane in a loop
// with a branch per lane, an image texel with one gather. Each texel packs four samples of a
// row, `stride` apart: texel (x, y) holds the luma at (x - pad + k * stride, y - pad), k = 0..3,
// coordinates clamped to the image when packed (motion_kernels.cpp). So a patch row costs a
// quarter of the loads, and the pad (radius + 1 on every side) leaves the kernel no clamping:
// p + offset is kept inside the image, and the patch and its gradient's neighbours reach at most
// radius + 1 beyond it.
layout(set = 0, binding = 0, rgba32f) uniform readonly image2D luma_a;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D luma_b;
// The flows and costs in, as texel buffers for the same reason (3% less time per flow).
layout(set = 0, binding = 2) uniform samplerBuffer flow_in;
layout(set = 0, binding = 3) uniform samplerBuffer cost_in;
layout(std430, set = 0, binding = 4) writeonly buffer FlowOut { vec2 flow_out[]; };
layout(std430, set = 0, binding = 5) writeonly buffer CostOut { float cost_out[]; };
// The patch as specialisation constants, so that the compiler can unroll the patch loops (a
// quarter less time per step on lavapipe than with the sizes as push constants).
layout(constant_id = 0) const int radius = 6;
// of the search's patch samples: rows and columns -radius, -radius + stride, ...
layout(constant_id = 1) const int stride = 2;
// The pass (MotionKernels::PatchPass). A constant, so each pipeline holds only its own pass's
// code: lavapipe runs both sides of every branch, masked.
const int search_step = 0, init_at_zero = 1, subpixel = 2, init_from_flow = 3;
layout(constant_id = 2) const int mode = search_step;
const int pad = radius + 1;  // of the packed luma images, on every side
layout(push_constant) uniform Params {
  ivec2 size;
  int jump;
  int search;
  int step;
  uint seed;
} pc;

// A search step compares one pixel's patch of A with up to five of B: A's texels are loaded
// once, into patch_a, where the patch has few texels (the patch loops unroll, so its indices are
// constants: 10% less time per step on lavapipe with the default patch's 14 texels, but with the
// 52 of 13x13 at stride 1 the registers spill and it takes 1.5x more).
const int texels_per_row = (2 * radius / stride + 4) / 4;
const int patch_rows = 2 * radius / stride + 1;
const bool cache_a = patch_rows * texels_per_row <= 16;
vec4 patch_a[cache_a ? patch_rows * texels_per_row : 1];

// The texel holding samples 4t .. 4t + 3 of the patch's row `row`, for the patch at p.
ivec2 patch_texel(ivec2 p, int row, int t) {
  return p + ivec2(pad - radius + 4 * t * stride, pad - radius + row * stride);
}

vec4 a_texel(ivec2 p, int row, int t) {
  if (cache_a) return patch_a[row * texels_per_row + t];
  return imageLoad(luma_a, patch_texel(p, row, t));
}

void load_patch_a(ivec2 p) {
  if (!cache_a) return;
  for (int row = 0; row < patch_rows; ++row)
    for (int t = 0; t < texels_per_row; ++t)
      patch_a[row * texels_per_row + t] = imageLoad(luma_a, patch_texel(p, row, t));
}

// `sum` plus the squares of d, the differences of a patch texel's samples 4t .. 4t + 3, in
// the reference's order; those past the row's last sample left out.
float add_texel_cost(float sum, vec4 d, int t) {
  const int samples = 2 * radius / stride + 1;  // per row
  sum += d.x * d.x;
  if (4 * t + 1 < samples) sum += d.y * d.y;
  if (4 * t + 2 < samples) sum += d.z * d.z;
  if (4 * t + 3 < samples) sum += d.w * d.w;
  return sum;
}

// The search's cost, summed in the reference's order (rows, then columns, both ascending), four
// columns per load.
float patch_cost(ivec2 p, ivec2 offset) {
  float sum = 0.0;
  for (int row = 0; row < patch_rows; ++row)
    for (int t = 0; t < texels_per_row; ++t)
      sum = add_texel_cost(
          sum, a_texel(p, row, t) - imageLoad(luma_b, patch_texel(p + offset, row, t)), t);
  return sum;
}

// The costs of four offsets at once, each summed as patch_cost sums it, each texel of A read
// once for the four: where A's patch is not kept in registers, a quarter less time per search
// step on lavapipe than four patch_cost calls.
vec4 patch_costs4(ivec2 p, ivec2 o0, ivec2 o1, ivec2 o2, ivec2 o3) {
  vec4 sum = vec4(0.0);
  for (int row = 0; row < patch_rows; ++row)
    for (int t = 0; t < texels_per_row; ++t) {
      const vec4 a = a_texel(p, row, t);
      sum.x = add_texel_cost(sum.x, a - imageLoad(luma_b, patch_texel(p + o0, row, t)), t);
      sum.y = add_texel_cost(sum.y, a - imageLoad(luma_b, patch_texel(p + o1, row, t)), t);
      sum.z = add_texel_cost(sum.z, a - imageLoad(luma_b, patch_texel(p + o2, row, t)), t);
      sum.w = add_texel_cost(sum.w, a - imageLoad(luma_b, patch_texel(p + o3, row, t)), t);
    }
  return sum;
}

// The subpixel step reads whole patch rows, one sample per slot. A texel at column c holds
// columns c + k * stride (k = 0..3), so the `stride` texels from column c0 + g hold the 4 * stride
// columns from c0 + g: a row of the default 13-sample patch with its two gradient neighbours
// costs 4 loads, at either stride (the unrolled loops put every sample in its own register).
const int row_group = 4 * stride;
const int row_slots = (2 * radius + 3 + row_group - 1) / row_group * row_group;
// The arrays' size: GLSL cannot copy arrays sized by a specialisation constant. The most any
// patch (radius <= 15, stride <= 16) needs; the slots past row_slots are never written or read.
const int max_row_slots = 64;

// Columns 0 .. samples - 1 of the packed row from texel `first`, of B or of A (slots past them
// stay 0; their texels are not loaded, so no load reaches past the pad).
float[max_row_slots] luma_row(bool from_b, ivec2 first, int samples) {
  float row[max_row_slots];
  for (int g = 0; g < row_slots; g += row_group)
    for (int t = 0; t < stride; ++t) {
      const int j = g + t;
      const ivec2 c = first + ivec2(j, 0);
      const vec4 v = j >= samples ? vec4(0.0)
                   : from_b       ? imageLoad(luma_b, c)
                                  : imageLoad(luma_a, c);
      for (int k = 0; k < 4; ++k) row[j + k * stride] = v[k];
    }
  return row;
}

// One Gauss-Newton (Lucas-Kanade) step over every sample of the patch: the sub-pixel shift d
// minimising sum (B(q + o + d) - A(q))^2, linearised with B's central-difference gradient,
// summed in the reference's order. B's rows above and below, kept from the row before and the
// next row's load, give the vertical gradient; B's rows start one column left of the patch, for
// the horizontal one. 8 loads per patch row and plain scalar sums: half the loads of walking
// four columns at a time with each texel's left and right neighbour texels, and about a third
// of its time on lavapipe.
vec2 subpixel_shift(ivec2 p, ivec2 best) {
  const int columns = 2 * radius + 1;
  const ivec2 a0 = p + ivec2(pad - radius);
  const ivec2 b0 = a0 + best - ivec2(1, 0);
  float hxx = 0.0, hxy = 0.0, hyy = 0.0, bx = 0.0, by = 0.0;
  float above[max_row_slots] = luma_row(true, b0 - ivec2(0, 1), columns + 2);
  float here[max_row_slots] = luma_row(true, b0, columns + 2);
  for (int dy = 0; dy < columns; ++dy) {
    const float below[max_row_slots] = luma_row(true, b0 + ivec2(0, dy + 1), columns + 2);
    const float a[max_row_slots] = luma_row(false, a0 + ivec2(0, dy), columns);
    for (int i = 0; i < columns; ++i) {
      const float gx = 0.5 * (here[i + 2] - here[i]);
      const float gy = 0.5 * (below[i + 1] - above[i + 1]);
      const float e = here[i + 1] - a[i];
      hxx += gx * gx;
      hxy += gx * gy;
      hyy += gy * gy;
      bx += gx * e;
      by += gy * e;
    }
    above = here;
    here = below;
  }
  const float det = hxx * hyy - hxy * hxy;
  const float trace = max(hxx + hyy, 1e-12);
  if (det > 1e-8 * trace * trace)
    return clamp(-vec2(hyy * bx - hxy * by, hxx * by - hxy * bx) / det, vec2(-1.0), vec2(1.0));
  return vec2(0.0);
}

ivec2 inside(ivec2 p, ivec2 offset) {
  return clamp_pixel(p + offset, pc.size) - p;
}

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (p.x >= pc.size.x || p.y >= pc.size.y) return;
  int index = p.y * pc.size.x + p.x;
  if (mode != subpixel) load_patch_a(p);
  if (mode == init_at_zero || mode == init_from_flow) {
    ivec2 start =
        mode == init_at_zero ? ivec2(0) : inside(p, ivec2(texelFetch(flow_in, index).xy));
    flow_out[index] = vec2(start);
    cost_out[index] = patch_cost(p, start);
    return;
  }
  ivec2 best = ivec2(texelFetch(flow_in, index).xy);
  float best_cost = texelFetch(cost_in, index).x;
  if (mode == subpixel) {
    flow_out[index] = vec2(best) + subpixel_shift(p, best);
    cost_out[index] = best_cost;
    return;
  }
  // Jump flooding: the neighbours' offsets, tried here (left, right, up, down; not those of
  // neighbours outside the image). Where A's patch is not in registers, their four costs are
  // computed at once, sharing A's loads; where it is, one at a time (at once, they need more
  // registers than there are). Offsets are fetched for every neighbour, clamped, rather than
  // skipped with `continue`: 10% less time per step on lavapipe.
  ivec2 candidates[4];
  bool tried[4];
  for (int n = 0; n < 4; ++n) {
    const ivec2 d = n == 0 ? ivec2(-pc.jump, 0) : n == 1 ? ivec2(pc.jump, 0)
                  : n == 2 ? ivec2(0, -pc.jump) : ivec2(0, pc.jump);
    const ivec2 q = clamp_pixel(p + d, pc.size);
    tried[n] = q == p + d;
    candidates[n] = inside(p, ivec2(texelFetch(flow_in, q.y * pc.size.x + q.x).xy));
  }
  const vec4 costs = cache_a ? vec4(0.0)
                             : patch_costs4(p, candidates[0], candidates[1], candidates[2],
                                            candidates[3]);
  for (int n = 0; n < 4; ++n)
    if (tried[n] && candidates[n] != best) {
      const float c = cache_a ? patch_cost(p, candidates[n]) : costs[n];
      if (c < best_cost) {
        best_cost = c;
        best = candidates[n];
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
