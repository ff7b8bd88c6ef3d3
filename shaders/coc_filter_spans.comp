#version 450
#extension GL_GOOGLE_include_directive : require
// CoC filtering of one MPI plane into its focal images with coc_filter.comp's disk weights, but
// in O(r) per pixel, from the plane's row prefix sums (mpi_row_prefix.comp) alone: row dy of a
// disk's whole rings (every tap with squared distance <= d2) is the span
// |dx| <= floor(sqrt(d2 - dy^2)), two reads; its straddling ring (the taps at the next squared
// distance, which have a fractional weight) is what the span out to that distance adds, two
// more reads in the same row.
//
// Planes come front to back, each composited "under" what the nearer planes left (the same
// result as "over" back to front), so that a pixel they have made opaque skips the disk sums of
// every plane behind.
//
// A pixel further from the plane's colour than a disk reaches gets nothing from that disk, so it
// skips that disk's sums, and returns at once where no disk of the plane reaches it: a tile that
// the content reaches holds many such pixels, and lavapipe saves work only where all the lanes
// of a vector skip it.
//
// Real-world occlusion and the alpha-weighted diopters are as in coc_filter.comp.
#include "mpi_common.glsl"

// An invocation filters `pixels` neighbouring pixels of a row: their spans in a row start and
// end one pixel apart, so 2 * pixels + 2 prefix sums give all their whole and straddling-ring
// spans (four for one pixel), and they share the rest of the row's work.
// Four were slower: 65 -> 101 ms for content/eval's slats scene at 1024x602 (one: 81 ms).
const int pixels = 2;
layout(local_size_x = 16 / pixels, local_size_y = 16) in;
layout(set = 0, binding = 0, rgba16f) uniform image2D focal;
// The blur table is a storage texel buffer: lavapipe loads a storage-buffer element lane by
// lane, with a branch per lane, and a uniform texel buffer's in a function call that spills
// every register around it; this is one inline gather. Per blur three texels, of which this
// filter reads two: ring_weight, inv_area, ring_d2, whole_d2; focal_origin, ... (the ints as
// float bits); see struct Blur in coc_filter.comp.
layout(set = 0, binding = 1, rgba32f) uniform readonly imageBuffer blurs;
struct Blur {
  float ring_weight;   // of the straddling ring's taps
  float inv_area;      // 1 / disk_area(radius)
  int ring_d2;         // the straddling ring's squared distance: how far the disk reaches
  ivec2 focal_origin;  // where the focal image starts in its atlas
  int whole_d2;        // taps out to this squared distance have weight 1
};
Blur blur_at(int b) {
  const vec4 t0 = imageLoad(blurs, 3 * b), t1 = imageLoad(blurs, 3 * b + 1);
  return Blur(t0.x, t0.y, floatBitsToInt(t0.z), floatBitsToInt(t1.xy), floatBitsToInt(t0.w));
}
// How far a disk reaches, squared, plus half a pixel^2, so that an integer squared distance
// compares safely with it.
float reach2_of(int ring_d2) {
  return float(ring_d2) + 0.5;
}
layout(set = 0, binding = 2, r32ui) uniform readonly uimageBuffer tile_list;
layout(set = 0, binding = 3, rg32f) uniform readonly image2D real_depth;  // r: D; 0: far or none
layout(set = 0, binding = 4, r32f) uniform image2D focal_depth;  // alpha * D, atlas as `focal`
// Whether to keep focal_depth (FocalStackSetup::keep_depth): a constant, so that the pipeline
// without it has none of its code (lavapipe runs both sides of a branch, masked).
layout(constant_id = 0) const bool write_depth = true;
layout(set = 0, binding = 5, rgba32f) uniform readonly image2D prefix;  // of this plane
// Per row (x: the row), the range its prefix sums cover, first | (last + 1) << 16
// (mpi_row_prefix.comp). An image rather than a uniform texel buffer, which lavapipe fetches in
// a function call that spills every register.
layout(set = 0, binding = 6, r32ui) uniform readonly uimage2D row_ranges;
// Of this plane, in its rows' ranges: the distance along the row to the nearest colour.
layout(set = 0, binding = 7, r32f) uniform readonly image2D row_distance;
layout(push_constant) uniform Params {
  ivec2 size;
  ivec2 tiles;
  ivec2 plane_origin;  // where the plane starts in the MPI atlas
  int plane;
  int first_blur;
  int blur_count;
  float plane_D;
  float hidden_above_D;  // the real surface hides the plane where it is nearer than this
} pc;

// A pixel that lets less than this through shows nothing of the planes behind (2^-16: below
// what any display or 16-bit image resolves).
const float opaque_below = 1.0 / 65536.0;

// floor(sqrt(v)) for 0 <= v < 2^24, exactly: rounded, a float's square root (within half of
// the root even where the device's sqrt is not exact) is the root's floor or one more, so one
// step down corrects it (a select, not a loop: lavapipe runs a loop as long as any lane does).
int isqrt(int v) {
  const int a = int(sqrt(float(v)) + 0.5);
  return a * a > v ? a - 1 : a;
}

// Row y's range of pixels with prefix sums: first, and one past the last (equal: none).
ivec2 row_range(int y) {
  const uint packed = imageLoad(row_ranges, ivec2(y, 0)).r;
  return ivec2(packed & 0xffffu, packed >> 16);
}

// How far a disk of squared radius d2 reaches along a row dy from its centre, given
// d2 - dy^2: -1 where the row is outside the disk.
int half_width(int v) {
  return v < 0 ? -1 : isqrt(max(v, 0));
}

// The prefix sum before x of row y (prefix sums covering `range`; beyond it, the sum is constant).
vec4 prefix_at(ivec2 range, int y, int x) {
  return imageLoad(prefix, ivec2(clamp(x, range.x, range.y), y));
}

// Row y of the disks around columns x .. x + pixels - 1: for each, the span of the whole rings
// (half width whole_w) plus ring_weight times what the span out to the straddling ring (ring_w)
// adds, which is that ring's taps in this row.
void add_row_sums(int x, int y, int whole_w, int ring_w, float ring_weight,
                  inout vec4 sum[pixels]) {
  const ivec2 range = row_range(y);
  // Pixel x's spans are [begin, end) and [ring_begin, ring_end), each later pixel's one further;
  // ring_begin is begin - 1 or begin, ring_end is end or end + 1.
  const int end = x + whole_w + 1, begin = min(x - whole_w, end);
  const int ring_end = x + ring_w + 1, ring_begin = min(x - ring_w, ring_end);
  vec4 before_begin[pixels + 1], from_end[pixels + 1];  // prefix sums at begin - 1 + i, end + i
  for (int i = 0; i <= pixels; ++i) {
    before_begin[i] = prefix_at(range, y, begin - 1 + i);
    from_end[i] = prefix_at(range, y, end + i);
  }
  const int ring_left = begin - ring_begin, ring_right = ring_end - end;
  for (int k = 0; k < pixels; ++k) {
    const vec4 whole = from_end[k] - before_begin[k + 1];
    const vec4 ring = (ring_right == 1 ? from_end[k + 1] : from_end[k]) -
                      (ring_left == 1 ? before_begin[k] : before_begin[k + 1]);
    sum[k] += whole + ring_weight * (ring - whole);
  }
}

// The distance from p to the nearest colour of its row, y (far_away or more where it has none),
// for the row's range of prefix sums and distances.
float distance_along_row(ivec2 range, ivec2 p, int y) {
  // beyond the range: from its end
  const int x = clamp(p.x, range.x, max(range.x, range.y - 1));
  const float along = float(abs(p.x - x)) + imageLoad(row_distance, ivec2(x, y)).r;
  // An empty row has no distances: it is selected out, not branched around.
  return range.x < range.y ? along : far_away;
}

// The squared distances from pixels x .. x + pixels - 1 of row y to the nearest colour of the
// plane where that is at most `reach` pixels, else more: the nearest over the rows within reach,
// each from its distance along the row (whole pixels, so the result is exact). No colour further
// up or down than the nearest of a pixel's own row can be nearer than that one, so the search
// stops there: at once for pixels with colour.
void distances2_to_colour(ivec2 p, int reach, out float d2[pixels]) {
  const ivec2 own_range = row_range(p.y);
  float furthest = 0.0;
  for (int k = 0; k < pixels; ++k) {
    const float own = distance_along_row(own_range, p + ivec2(k, 0), p.y);
    d2[k] = own * own;
    furthest = max(furthest, own);
  }
  const int rows = min(reach, int(furthest));
  for (int dy = max(-rows, -p.y); dy <= min(rows, pc.size.y - 1 - p.y); ++dy) {
    const int y = p.y + dy;
    const ivec2 range = row_range(y);
    for (int k = 0; k < pixels; ++k) {
      const float along = distance_along_row(range, p + ivec2(k, 0), y);
      d2[k] = min(d2[k], along * along + float(dy * dy));
    }
  }
}

// The squared distance to colour of a pixel that gets nothing: beyond every disk's reach.
const float unreached = 4.0 * far_away * far_away;

void main() {
  int per_plane = pc.tiles.x * pc.tiles.y;
  const uint tile = imageLoad(tile_list, pc.plane * per_plane + int(gl_WorkGroupID.x)).r;
  const ivec2 p =
      unpack_tile(tile) * 16 + ivec2(pixels * gl_LocalInvocationID.x, gl_LocalInvocationID.y);
  if (!inside(p, pc.size)) return;
  // A plane's blurs come by ascending radius, so the last reaches furthest.
  const int widest = pc.first_blur + pc.blur_count - 1;
  const float widest_reach2 = reach2_of(floatBitsToInt(imageLoad(blurs, 3 * widest).z));
  float colour_distance2[pixels];
  distances2_to_colour(p, int(sqrt(widest_reach2)), colour_distance2);
  float nearest2 = unreached;
  for (int k = 0; k < pixels; ++k) {
    const ivec2 pk = p + ivec2(k, 0);
    // outside an image of a width that is no multiple of `pixels`, or hidden by the real surface
    if (pk.x >= pc.size.x || imageLoad(real_depth, min(pk, pc.size - 1)).r > pc.hidden_above_D)
      colour_distance2[k] = unreached;
    nearest2 = min(nearest2, colour_distance2[k]);
  }
  if (nearest2 > widest_reach2) return;
  // Widest first: the disks that reach the pixels are the first ones, so the loop ends for a
  // vector once none of its pixels is reached (lavapipe runs the body of a loop, or of an if,
  // whatever lanes are active: only a loop whose lanes have all left stops costing).
  for (int b = widest; b >= pc.first_blur; --b) {
    const Blur blur = blur_at(b);
    const float reach2 = reach2_of(blur.ring_d2);
    if (nearest2 > reach2) break;
    // Planes come front to back: what the nearer ones left lets this much through.
    vec4 front[pixels];
    bool open[pixels];
    bool any_open = false;
    for (int k = 0; k < pixels; ++k) {
      front[k] = imageLoad(focal, blur.focal_origin + min(p + ivec2(k, 0), pc.size - 1));
      open[k] = colour_distance2[k] <= reach2 && 1.0 - front[k].a >= opaque_below;
      any_open = any_open || open[k];
    }
    if (!any_open) continue;
    // Row by row, the spans of the whole rings (every tap out to whole_d2) and the spans out to
    // the straddling ring, whose taps are where the second is wider and weigh ring_weight. One
    // loop for both: lavapipe runs every loop's body at least once, whether any lane needs it
    // or not, and blends every value a loop carries by the lanes still in it.
    const int rows = isqrt(blur.ring_d2);
    vec4 sum[pixels];
    for (int k = 0; k < pixels; ++k) sum[k] = vec4(0.0);
    for (int dy = max(-rows, -p.y); dy <= min(rows, pc.size.y - 1 - p.y); ++dy) {
      const int whole_w = half_width(blur.whole_d2 - dy * dy);
      // No lattice distance lies between whole_d2 and ring_d2, so the ring reaches at most one
      // pixel further along the row: a test instead of a second square root.
      const int next = whole_w + 1;
      const int ring_w = next * next + dy * dy <= blur.ring_d2 ? next : whole_w;
      add_row_sums(p.x, p.y + dy, whole_w, ring_w, blur.ring_weight, sum);
    }
    for (int k = 0; k < pixels; ++k) {
      const vec4 layer = sum[k] * blur.inv_area;
      if (!open[k] || layer.a <= 0.0) continue;  // premultiplied: nothing to composite
      const ivec2 q = blur.focal_origin + p + ivec2(k, 0);
      const float transmitted = 1.0 - front[k].a;
      imageStore(focal, q, front[k] + transmitted * layer);
      if (write_depth) {
        float depth = imageLoad(focal_depth, q).r;
        imageStore(focal_depth, q, vec4(depth + transmitted * layer.a * pc.plane_D));
      }
    }
  }
}
