#version 450
#extension GL_GOOGLE_include_directive : require
// Edge dilation, one iteration over one plane: every empty, occluded plane pixel takes the
// average colour and alpha of the non-empty pixels of its plane within a size x size window;
// all other pixels with anything in them are copied. The first iteration runs over the tiles
// that content can reach in all iterations (mpi_tile_reach.comp, from the occupancy before
// dilation); the others are empty in both atlases, which are cleared when the MPI is begun.
// Marks the tiles it fills in the occupancy, so that it is the dilated MPI's when the filter
// lists its tiles, and in `changed`: a later iteration runs only over the tiles next to one the
// iteration before it changed. Elsewhere that iteration would change nothing, and its
// destination holds the result already: the iteration before the last left it equal to the
// source there.
#include "mpi_common.glsl"

// An invocation dilates a column of `strip` pixels of its tile. Their windows are made of the
// same rows (each row's sum is added to the pixels whose window holds it), so that it loads
// size x (strip + size - 1) texels instead of size^2 per pixel: dilation 25 -> 15 ms on
// content/eval's perforated scene at 1024x602 (4 pixels: 17 ms, 16: 16 ms).
const int strip = 8;
layout(local_size_x = 16, local_size_y = 16 / strip) in;
layout(set = 0, binding = 0, rgba16f) uniform readonly image2D source;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image2D destination;
layout(set = 0, binding = 2, rg32f) uniform readonly image2D primary_plane;  // in r
layout(set = 0, binding = 3, r32ui) uniform readonly uimageBuffer tile_list;
layout(set = 0, binding = 4, r32ui) uniform writeonly uimageBuffer occupied;
layout(set = 0, binding = 5, r32ui) uniform writeonly uimageBuffer changed;  // as occupied
layout(push_constant) uniform Params {
  ivec2 size;
  ivec2 tiles;
  ivec2 plane_origin;  // where the plane starts in the atlases
  int plane;
  int radius;  // (size - 1) / 2
} pc;

void main() {
  // Push constants first (see mpi_common.glsl).
  const ivec2 size = pc.size, origin = pc.plane_origin;
  const int plane = pc.plane, radius = pc.radius;
  int per_plane = pc.tiles.x * pc.tiles.y;
  const uint tile = imageLoad(tile_list, plane * per_plane + int(gl_WorkGroupID.x)).r;
  const ivec2 top =
      unpack_tile(tile) * 16 + ivec2(gl_LocalInvocationID.x, gl_LocalInvocationID.y * strip);
  if (top.x >= size.x || top.y >= size.y) return;
  vec4 v[strip];
  bool fill[strip];
  bool any_fill = false;
  for (int i = 0; i < strip; ++i) {
    const ivec2 p = top + ivec2(0, i);
    const bool in_image = p.y < size.y;
    v[i] = in_image ? imageLoad(source, origin + p) : vec4(0.0);
    fill[i] = in_image && v[i].a == 0.0 && int(imageLoad(primary_plane, p).r) > plane;
    any_fill = any_fill || fill[i];
  }
  if (any_fill) {
    // The windows clipped to the image, and each tap selected rather than branched on (lavapipe
    // runs both sides of a branch).
    vec4 sum[strip];
    float count[strip];
    for (int i = 0; i < strip; ++i) {
      sum[i] = vec4(0.0);
      count[i] = 0.0;
    }
    const int lo_x = max(top.x - radius, 0), hi_x = min(top.x + radius, size.x - 1);
    const int lo_y = max(top.y - radius, 0);
    const int hi_y = min(top.y + strip - 1 + radius, size.y - 1);
    for (int y = lo_y; y <= hi_y; ++y) {
      vec4 row_sum = vec4(0.0);
      float row_count = 0.0;
      for (int x = lo_x; x <= hi_x; ++x) {
        const vec4 s = imageLoad(source, origin + ivec2(x, y));
        const bool coloured = s.a > 0.0;
        row_sum += mix(vec4(0.0), s, bvec4(coloured));
        row_count += coloured ? 1.0 : 0.0;
      }
      for (int i = 0; i < strip; ++i) {  // the pixels whose windows hold row y
        const bool covers = abs(y - (top.y + i)) <= radius;
        sum[i] += covers ? row_sum : vec4(0.0);
        count[i] += covers ? row_count : 0.0;
      }
    }
    for (int i = 0; i < strip; ++i)
      if (fill[i] && count[i] > 0.0) {
        v[i] = sum[i] / count[i];
        const int tile_index = occupancy_index(plane, top + ivec2(0, i), size);
        imageStore(occupied, tile_index, uvec4(1u));
        imageStore(changed, tile_index, uvec4(1u));
      }
  }
  // An empty pixel that stays empty was so in every earlier iteration, and both atlases are
  // cleared when the MPI is begun: the destination holds its zero already.
  for (int i = 0; i < strip; ++i)
    if (v[i] != vec4(0.0)) imageStore(destination, origin + top + ivec2(0, i), v[i]);
}
