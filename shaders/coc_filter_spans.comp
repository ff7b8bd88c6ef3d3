#version 450
#extension GL_GOOGLE_include_directive : require
// CoC filtering of one MPI plane into its focal images with coc_filter.comp's disk weights, but
// in O(r) per pixel: the whole rings of a disk (every tap with squared distance <= d2) are, row
// by row, spans |dx| <= floor(sqrt(d2 - dy^2)), each summed from the plane's row prefix sums
// (mpi_row_prefix.comp) with two reads; the straddling ring's taps, a handful at one distance,
// are read one by one with their fractional weight.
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
layout(set = 0, binding = 0, rgba16f) uniform readonly image2D mpi;
layout(set = 0, binding = 1, rgba32f) uniform image2D focal;
// The tables are texel buffers, not storage buffers: lavapipe loads a storage-buffer element
// lane by lane, with a branch per lane, and a texel with one gather.
layout(set = 0, binding = 2) uniform samplerBuffer taps;  // dx, dy, distance, ring end
// Per blur two texels: focal_image, full_end, ring_end, ring_weight (the ints as float bits),
// then inv_area, radius, focal_origin (as float bits); see struct Blur in coc_filter.comp.
layout(set = 0, binding = 3) uniform samplerBuffer blurs;
struct Blur {
  int full_end;       // taps [0, full_end) have weight 1
  int ring_end;       // taps [full_end, ring_end), the partial ring, have weight ring_weight
  float ring_weight;
  float inv_area;     // 1 / disk_area(radius)
  ivec2 focal_origin;  // where the focal image starts in its atlas
};
Blur blur_at(int b) {
  const vec4 t0 = texelFetch(blurs, 2 * b), t1 = texelFetch(blurs, 2 * b + 1);
  return Blur(floatBitsToInt(t0.y), floatBitsToInt(t0.z), t0.w, t1.x, floatBitsToInt(t1.zw));
}
layout(std430, set = 0, binding = 4) readonly buffer TileLists { uint tile_list[]; };
layout(set = 0, binding = 5, r32f) uniform readonly image2D real_depth;  // D; 0: far or none
layout(set = 0, binding = 6, r32f) uniform image2D focal_depth;  // alpha * D, atlas as `focal`
layout(set = 0, binding = 7, rgba32f) uniform readonly image2D prefix;  // of this plane
layout(set = 0, binding = 8) uniform isamplerBuffer row_ranges;  // per row: first, last
// Of this plane, in its rows' ranges: the distance along the row to the nearest colour.
layout(set = 0, binding = 9, r32f) uniform readonly image2D row_distance;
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

// A pixel of the plane, 0 outside the image: read clamped, then selected (lavapipe runs both
// sides of a branch, so a branch would only add its mask).
vec4 tap(ivec2 p) {
  const vec4 t = imageLoad(mpi, pc.plane_origin + clamp(p, ivec2(0), pc.size - 1));
  return mix(vec4(0.0), t, bvec4(inside(p, pc.size)));
}

// A pixel that lets less than this through shows nothing of the planes behind (2^-16: below
// what any display or 16-bit image resolves).
const float opaque_below = 1.0 / 65536.0;

// floor(sqrt(v)) for 0 <= v < 2^24, exactly: a float's square root is within one of it, so one
// step each way corrects it (selects, not loops: lavapipe runs a loop as long as any lane does).
int isqrt(int v) {
  int a = int(sqrt(float(v)));
  a -= a * a > v ? 1 : 0;
  a += (a + 1) * (a + 1) <= v ? 1 : 0;
  return a;
}

// The sum of the plane's pixels x0..x1 of row y (a row of the image; any x0 <= x1 + 1): the
// prefix sums before x1 + 1 and before x0, each clamped into the row's range, with no branch.
vec4 span(int y, int x0, int x1) {
  const ivec2 range = texelFetch(row_ranges, y).xy;
  return imageLoad(prefix, ivec2(clamp(x1 + 1, range.x, range.y + 1), y)) -
         imageLoad(prefix, ivec2(clamp(x0, range.x, range.y + 1), y));
}

// How far the disk of a blur reaches, squared: its last tap's (taps are by distance), plus half
// a pixel^2 so that an integer squared distance compares safely against a rounded one.
float reach2_of(Blur blur) {
  const float reach = texelFetch(taps, blur.ring_end - 1).z;
  return reach * reach + 0.5;
}

// The squared distance from p to the nearest colour of the plane if that is at most `reach`
// pixels, else more: the nearest over the rows within reach, each from its distance along the
// row (whole pixels, so the result is exact).
float distance2_to_colour(ivec2 p, int reach) {
  float d2 = far_away * far_away;
  for (int dy = max(-reach, -p.y); dy <= min(reach, pc.size.y - 1 - p.y); ++dy) {
    const ivec2 range = texelFetch(row_ranges, p.y + dy).xy;
    const int x = clamp(p.x, range.x, max(range.x, range.y));  // beyond the range: from its end
    const float along = float(abs(p.x - x)) + imageLoad(row_distance, ivec2(x, p.y + dy)).r;
    // An empty row ([0, -1]) has no distances: it is selected out, not branched around.
    d2 = range.x <= range.y ? min(d2, along * along + float(dy * dy)) : d2;
  }
  return d2;
}

void main() {
  int per_plane = pc.tiles.x * pc.tiles.y;
  ivec2 p = unpack_tile(tile_list[pc.plane * per_plane + int(gl_WorkGroupID.x)]) * 16 +
            ivec2(gl_LocalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  if (imageLoad(real_depth, p).r > pc.hidden_above_D) return;
  // A plane's blurs come by ascending radius, so the last reaches furthest.
  const float widest_reach2 = reach2_of(blur_at(pc.first_blur + pc.blur_count - 1));
  const float colour_distance2 = distance2_to_colour(p, int(sqrt(widest_reach2)));
  if (colour_distance2 > widest_reach2) return;
  for (int b = pc.first_blur; b < pc.first_blur + pc.blur_count; ++b) {
    const Blur blur = blur_at(b);
    if (colour_distance2 > reach2_of(blur)) continue;
    // Planes come front to back: what the nearer ones left lets this much through.
    ivec2 q = blur.focal_origin + p;
    vec4 front = imageLoad(focal, q);
    float transmitted = 1.0 - front.a;
    if (transmitted < opaque_below) continue;
    // The whole rings: every tap out to the last one before full_end (taps are by distance).
    float reach = texelFetch(taps, blur.full_end - 1).z;
    int d2 = int(round(reach * reach));
    int rows = isqrt(d2);
    vec4 whole = vec4(0.0);
    for (int dy = max(-rows, -p.y); dy <= min(rows, pc.size.y - 1 - p.y); ++dy) {
      int half_width = isqrt(d2 - dy * dy);
      whole += span(p.y + dy, p.x - half_width, p.x + half_width);
    }
    vec4 ring = vec4(0.0);
    for (int k = blur.full_end; k < blur.ring_end; ++k)
      ring += tap(p + ivec2(texelFetch(taps, k).xy));
    vec4 layer = (whole + blur.ring_weight * ring) * blur.inv_area;
    if (layer.a <= 0.0) continue;  // premultiplied: nothing to composite
    imageStore(focal, q, front + transmitted * layer);
    float depth = imageLoad(focal_depth, q).r;
    imageStore(focal_depth, q, vec4(depth + transmitted * layer.a * pc.plane_D));
  }
}
