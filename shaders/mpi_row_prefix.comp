#version 450
#extension GL_GOOGLE_include_directive : require
// Row prefix sums of one MPI plane, for the spans filter (coc_filter_spans.comp): a disk is a
// stack of horizontal spans, and with prefix[x] = sum of the row's pixels before x a span costs
// two reads. One invocation sums one row, in order, over the row's occupied tiles only: the
// range [first, last] of pixels it covers is written beside it (as first | (last + 1) << 16;
// 0: nothing there), and prefix[first .. last + 1] (so the image is one pixel wider than the
// plane); the filter clamps its reads into that range, where the prefix is 0 before `first`
// and the row's sum after `last`. Summed in order, a run of empty pixels leaves the sum
// unchanged, so a span over empty pixels sums to exactly 0.
//
// Beside the sums it writes, per pixel of the range, the distance along the row to the nearest
// pixel with colour (alpha > 0; at least `far_away` where the row has none), from which the
// filter tells the pixels that no disk of the plane reaches (coc_filter_spans.comp).
#include "mpi_common.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, rgba16f) uniform readonly image2D mpi;
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D prefix;  // one plane
layout(set = 0, binding = 2, r32ui) uniform readonly uimageBuffer occupied;
// One 32-bit texel per row, which costs a quarter of an RGBA32 one to store and to load.
layout(set = 0, binding = 3, r32ui) uniform writeonly uimage2D row_ranges;
layout(set = 0, binding = 4, r32f) uniform image2D row_distance;  // one plane
layout(push_constant) uniform Params {
  ivec2 size;
  ivec2 tiles;
  ivec2 plane_origin;  // where the plane starts in the MPI atlas
  int plane;
} pc;

void main() {
  int y = int(gl_GlobalInvocationID.x);
  if (y >= pc.size.y) return;
  int row_tiles = (pc.plane * pc.tiles.y + y / 16) * pc.tiles.x;
  int first_tile = pc.tiles.x, last_tile = -1;
  for (int t = 0; t < pc.tiles.x; ++t)
    if (imageLoad(occupied, row_tiles + t).r != 0u) {
      first_tile = min(first_tile, t);
      last_tile = t;
    }
  int first = first_tile * 16, last = min(last_tile * 16 + 15, pc.size.x - 1);
  if (first > last) {  // an empty row: its one entry, prefix[0], is 0
    first = 0;
    last = -1;
  }
  imageStore(row_ranges, ivec2(y, 0), uvec4(uint(first) | uint(last + 1) << 16));
  // Left to right: the sums, and the distance to the nearest colour at or left of x; then right
  // to left, the nearer of that and the nearest colour right of x.
  vec4 sum = vec4(0.0);
  float colour_x = -far_away;
  for (int x = first; x <= last; ++x) {
    const vec4 texel = imageLoad(mpi, pc.plane_origin + ivec2(x, y));
    imageStore(prefix, ivec2(x, y), sum);
    sum += texel;
    if (texel.a > 0.0) colour_x = float(x);
    imageStore(row_distance, ivec2(x, y), vec4(float(x) - colour_x));
  }
  imageStore(prefix, ivec2(last + 1, y), sum);
  colour_x = 2.0 * far_away;
  for (int x = last; x >= first; --x) {
    const float left = imageLoad(row_distance, ivec2(x, y)).r;
    if (left == 0.0) colour_x = float(x);
    imageStore(row_distance, ivec2(x, y), vec4(min(left, colour_x - float(x))));
  }
}
