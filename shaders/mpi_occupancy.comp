#version 450
#extension GL_GOOGLE_include_directive : require
// Marks which 16x16 tiles of each MPI plane hold any colour, so that the CoC filter can skip
// work wherever no blur kernel reaches content. One invocation per tile, stopping at the first
// covered pixel: a workgroup per tile that meets in shared memory costs lavapipe two barriers
// per workgroup: 125 ms at 1024x602 with 32 planes, about 14 ms this way.
#include "mpi_common.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, rgba16f) uniform readonly image2D mpi;
layout(std430, set = 0, binding = 1) writeonly buffer Occupancy { uint occupied[]; };
layout(push_constant) uniform Params {
  ivec2 size;
  int columns;
  int planes;
  ivec2 tiles;  // per plane
} pc;

void main() {
  int index = int(gl_GlobalInvocationID.x);  // (plane * tiles.y + tile.y) * tiles.x + tile.x
  int per_plane = pc.tiles.x * pc.tiles.y;
  if (index >= per_plane * pc.planes) return;
  int plane = index / per_plane;
  int in_plane = index - plane * per_plane;
  ivec2 first = ivec2(in_plane % pc.tiles.x, in_plane / pc.tiles.x) * 16;
  ivec2 last = min(first + 15, pc.size - 1);
  ivec2 origin = atlas_origin(plane, pc.columns, pc.size);
  bool any_content = false;
  for (int y = first.y; y <= last.y && !any_content; ++y)
    for (int x = first.x; x <= last.x && !any_content; ++x)
      any_content = imageLoad(mpi, origin + ivec2(x, y)).a > 0.0;
  occupied[index] = any_content ? 1u : 0u;
}
