#version 450
#extension GL_GOOGLE_include_directive : require
// Empties one plane's listed tiles in both MPI atlases: the tiles with colour after the last
// filter pass (its occupancy), the only ones any pass of that frame wrote colour into, so the
// next frame starts from empty atlases without clearing all of them.
#include "mpi_common.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(set = 0, binding = 0, rgba16f) uniform writeonly image2D mpi_a;
layout(set = 0, binding = 1, rgba16f) uniform writeonly image2D mpi_b;
layout(set = 0, binding = 2, r32ui) uniform readonly uimageBuffer tile_list;
layout(push_constant) uniform Params {
  ivec2 size;
  ivec2 tiles;
  ivec2 plane_origin;  // where the plane starts in the atlases
  int plane;
} pc;

void main() {
  int per_plane = pc.tiles.x * pc.tiles.y;
  const uint tile = imageLoad(tile_list, pc.plane * per_plane + int(gl_WorkGroupID.x)).r;
  ivec2 p = unpack_tile(tile) * 16 + ivec2(gl_LocalInvocationID.xy);
  if (!inside(p, pc.size)) return;
  ivec2 a = pc.plane_origin + p;
  imageStore(mpi_a, a, vec4(0.0));
  imageStore(mpi_b, a, vec4(0.0));
}
