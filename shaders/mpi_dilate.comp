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

layout(local_size_x = 16, local_size_y = 16) in;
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
  int per_plane = pc.tiles.x * pc.tiles.y;
  const uint tile = imageLoad(tile_list, pc.plane * per_plane + int(gl_WorkGroupID.x)).r;
  ivec2 p = unpack_tile(tile) * 16 + ivec2(gl_LocalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  ivec2 origin = pc.plane_origin;
  vec4 v = imageLoad(source, origin + p);
  if (v.a == 0.0 && int(imageLoad(primary_plane, p).r) > pc.plane) {
    // The window clipped to the image, and each tap selected rather than branched on (lavapipe
    // runs both sides of a branch).
    const ivec2 lo = max(p - pc.radius, ivec2(0)), hi = min(p + pc.radius, pc.size - 1);
    vec4 sum = vec4(0.0);
    float count = 0.0;
    for (int y = lo.y; y <= hi.y; ++y)
      for (int x = lo.x; x <= hi.x; ++x) {
        const vec4 s = imageLoad(source, origin + ivec2(x, y));
        const bool coloured = s.a > 0.0;
        sum += mix(vec4(0.0), s, bvec4(coloured));
        count += coloured ? 1.0 : 0.0;
      }
    if (count > 0.0) {
      v = sum / count;
      const int tile = occupancy_index(pc.plane, p, pc.size);
      imageStore(occupied, tile, uvec4(1u));
      imageStore(changed, tile, uvec4(1u));
    }
  }
  // An empty pixel that stays empty was so in every earlier iteration, and both atlases are
  // cleared when the MPI is begun: the destination holds its zero already.
  if (v != vec4(0.0)) imageStore(destination, origin + p, v);
}
