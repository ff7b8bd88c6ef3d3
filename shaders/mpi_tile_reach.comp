#version 450
// Lists, per MPI plane, the tiles that content of that plane can reach: those with an occupied
// tile within reach[plane] tiles. Passes run over these lists by indirect dispatch (one
// workgroup per tile), so empty regions of a plane cost nothing.

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, r32ui) uniform readonly uimageBuffer occupied;
layout(std430, set = 0, binding = 1) readonly buffer Reach { int reach[]; };  // per plane, tiles
// Per plane a VkDispatchIndirectCommand (x = tile count, set to 0, 1, 1 by the host) + padding.
layout(std430, set = 0, binding = 2) buffer TileCounts { uint tile_args[]; };
// Per plane, tiles_per_plane slots of tiles, packed x | y << 16 (readers unpack with shifts:
// integer division is slow on CPU implementations).
layout(std430, set = 0, binding = 3) writeonly buffer TileLists { uint tile_list[]; };
layout(push_constant) uniform Params {
  ivec2 tiles;  // per plane
  int planes;
} pc;

void main() {
  int index = int(gl_GlobalInvocationID.x);
  int per_plane = pc.tiles.x * pc.tiles.y;
  if (index >= per_plane * pc.planes) return;
  int plane = index / per_plane;
  int local_index = index - plane * per_plane;
  ivec2 tile = ivec2(local_index % pc.tiles.x, local_index / pc.tiles.x);
  int r = reach[plane];
  ivec2 lo = max(tile - r, ivec2(0));
  ivec2 hi = min(tile + r, pc.tiles - 1);
  bool found = false;
  for (int y = lo.y; y <= hi.y && !found; ++y)
    for (int x = lo.x; x <= hi.x && !found; ++x)
      found = imageLoad(occupied, plane * per_plane + y * pc.tiles.x + x).r != 0u;
  if (!found) return;
  uint slot = atomicAdd(tile_args[plane * 4], 1u);
  tile_list[plane * per_plane + int(slot)] = uint(tile.x) | (uint(tile.y) << 16);
}
