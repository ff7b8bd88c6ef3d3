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

layout(local_size_x = 16, local_size_y = 16) in;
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

// The sum of the plane's pixels x - w .. x + w of row y (a row of the image, whose prefix sums
// cover `range`), 0 for w = -1: the prefix sums before x + w + 1 and before x - w, each clamped
// into the row's range, with no branch.
vec4 span(ivec2 range, int y, int x, int w) {
  const int end = x + w + 1, begin = min(x - w, end);
  return imageLoad(prefix, ivec2(clamp(end, range.x, range.y), y)) -
         imageLoad(prefix, ivec2(clamp(begin, range.x, range.y), y));
}

// How far a disk of squared radius d2 reaches along a row dy from its centre, given
// d2 - dy^2: -1 where the row is outside the disk.
int half_width(int v) {
  return v < 0 ? -1 : isqrt(max(v, 0));
}

// Row y of a disk around column x: the span of the whole rings, half width whole_w, plus
// ring_weight times what the span out to the straddling ring (ring_w) adds, which is that
// ring's taps in this row.
vec4 row_sum(int x, int y, int whole_w, int ring_w, float ring_weight) {
  const ivec2 range = row_range(y);
  const vec4 whole = span(range, y, x, whole_w);
  return whole + ring_weight * (span(range, y, x, ring_w) - whole);
}

// The distance from p to the nearest colour of its row, y (far_away or more where it has none).
float distance_along_row(ivec2 p, int y) {
  const ivec2 range = row_range(y);
  // beyond the range: from its end
  const int x = clamp(p.x, range.x, max(range.x, range.y - 1));
  const float along = float(abs(p.x - x)) + imageLoad(row_distance, ivec2(x, y)).r;
  // An empty row has no distances: it is selected out, not branched around.
  return range.x < range.y ? along : far_away;
}

// The squared distance from p to the nearest colour of the plane if that is at most `reach`
// pixels, else more: the nearest over the rows within reach, each from its distance along the
// row (whole pixels, so the result is exact). No colour further up or down than the nearest
// of p's own row can be nearer than that one, so the search stops there: at once for a pixel
// with colour.
float distance2_to_colour(ivec2 p, int reach) {
  const float own = distance_along_row(p, p.y);
  const int rows = min(reach, int(own));
  float d2 = own * own;
  for (int dy = max(-rows, -p.y); dy <= min(rows, pc.size.y - 1 - p.y); ++dy) {
    const float along = distance_along_row(p, p.y + dy);
    d2 = min(d2, along * along + float(dy * dy));
  }
  return d2;
}

void main() {
  int per_plane = pc.tiles.x * pc.tiles.y;
  const uint tile = imageLoad(tile_list, pc.plane * per_plane + int(gl_WorkGroupID.x)).r;
  ivec2 p = unpack_tile(tile) * 16 + ivec2(gl_LocalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  if (imageLoad(real_depth, p).r > pc.hidden_above_D) return;
  // A plane's blurs come by ascending radius, so the last reaches furthest.
  const int widest = pc.first_blur + pc.blur_count - 1;
  const float widest_reach2 = reach2_of(floatBitsToInt(imageLoad(blurs, 3 * widest).z));
  const float colour_distance2 = distance2_to_colour(p, int(sqrt(widest_reach2)));
  if (colour_distance2 > widest_reach2) return;
  // Widest first: the disks that reach the pixel are the first ones, so the loop ends for a
  // vector once none of its pixels is reached (lavapipe runs the body of a loop, or of an if,
  // whatever lanes are active: only a loop whose lanes have all left stops costing).
  for (int b = pc.first_blur + pc.blur_count - 1; b >= pc.first_blur; --b) {
    const Blur blur = blur_at(b);
    if (colour_distance2 > reach2_of(blur.ring_d2)) break;
    // Planes come front to back: what the nearer ones left lets this much through.
    const ivec2 q = blur.focal_origin + p;
    const vec4 front = imageLoad(focal, q);
    const float transmitted = 1.0 - front.a;
    if (transmitted < opaque_below) continue;
    // Row by row, the span of the whole rings (every tap out to whole_d2) and the span out to
    // the straddling ring, whose taps are where the second is wider and weigh ring_weight. One
    // loop and one sum for both: lavapipe runs every loop's body at least once, whether any
    // lane needs it or not, and blends every value a loop carries by the lanes still in it.
    const int rows = isqrt(blur.ring_d2);
    vec4 sum = vec4(0.0);
    for (int dy = max(-rows, -p.y); dy <= min(rows, pc.size.y - 1 - p.y); ++dy) {
      const int whole_w = half_width(blur.whole_d2 - dy * dy);
      // No lattice distance lies between whole_d2 and ring_d2, so the ring reaches at most one
      // pixel further along the row: a test instead of a second square root.
      const int next = whole_w + 1;
      const int ring_w = next * next + dy * dy <= blur.ring_d2 ? next : whole_w;
      sum += row_sum(p.x, p.y + dy, whole_w, ring_w, blur.ring_weight);
    }
    const vec4 layer = sum * blur.inv_area;
    if (layer.a <= 0.0) continue;  // premultiplied: nothing to composite
    imageStore(focal, q, front + transmitted * layer);
    if (write_depth) {
      float depth = imageLoad(focal_depth, q).r;
      imageStore(focal_depth, q, vec4(depth + transmitted * layer.a * pc.plane_D));
    }
  }
}
