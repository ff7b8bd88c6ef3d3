#version 450
#extension GL_GOOGLE_include_directive : require
// Marks which 16x16 tiles of each MPI plane hold any colour, so that the CoC filter can skip
// work wherever no blur kernel reaches content.
#include "mpi_common.glsl"

layout(local_size_x = 16, local_size_y = 16) in;
layout(set = 0, binding = 0, rgba16f) uniform readonly image2D mpi;
layout(std430, set = 0, binding = 1) writeonly buffer Occupancy { uint occupied[]; };
layout(push_constant) uniform Params {
  ivec2 size;
  int columns;
  int planes;
  ivec2 tiles;  // per plane
} pc;

shared uint any_content;

void main() {
  if (gl_LocalInvocationIndex == 0) any_content = 0u;
  barrier();
  int plane = int(gl_WorkGroupID.y) / pc.tiles.y;
  ivec2 tile = ivec2(gl_WorkGroupID.x, int(gl_WorkGroupID.y) % pc.tiles.y);
  ivec2 p = tile * 16 + ivec2(gl_LocalInvocationID.xy);
  if (plane < pc.planes && inside(p, pc.size) &&
      imageLoad(mpi, atlas_origin(plane, pc.columns, pc.size) + p).a > 0.0)
    atomicOr(any_content, 1u);
  barrier();
  if (gl_LocalInvocationIndex == 0 && plane < pc.planes)
    occupied[(plane * pc.tiles.y + tile.y) * pc.tiles.x + tile.x] = any_content;
}
