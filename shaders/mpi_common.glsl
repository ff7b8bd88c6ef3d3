// Shared by the focal-stack passes. An atlas holds the planes (or focal images) of a stack side
// by side in one 2D image: image i sits at column i % columns, row i / columns.
//
// The passes that write the MPI copy their push constants into locals before any invocation
// returns: lavapipe loads a push constant read after a divergent return lane by lane, for the
// lanes still running (eight scalar loads a vector).

// Where image image_index (below 2^20) starts in the atlas, once per invocation. Without an
// integer division, which CPU implementations such as lavapipe run lane by lane (eight
// divisions a vector where the index varies, as a pixel's plane does): (i + 0.5) / columns is
// at least 0.5 / columns from any integer, far more than a float division's error, so its
// integer part is i / columns.
ivec2 atlas_origin(int image_index, int columns, ivec2 size) {
  const int row = int((float(image_index) + 0.5) / float(columns));
  return ivec2(image_index - row * columns, row) * size;
}

// The index of the 16x16 tile holding pixel p of a plane in an occupancy buffer (one uint per
// tile of each plane, 1 where the plane has colour): passes that write colour into a plane mark
// its tile, so that no pass has to scan the planes for it.
int occupancy_index(int plane, ivec2 p, ivec2 size) {
  const ivec2 tiles = (size + 15) >> 4;
  return (plane * tiles.y + (p.y >> 4)) * tiles.x + (p.x >> 4);
}

// A tile of a mpi_tile_reach.comp list.
ivec2 unpack_tile(uint packed) {
  return ivec2(int(packed & 0xffffu), int(packed >> 16));
}

// A distance in pixels beyond any image's (rows and planes are far smaller).
const float far_away = 65536.0;

bool inside(ivec2 p, ivec2 size) {
  return all(greaterThanEqual(p, ivec2(0))) && all(lessThan(p, size));
}

// MPI planes are equally spaced in diopters from far_D (plane 0) to the nearest plane.
int plane_of(float depth_m, float far_D, float step_D, int planes) {
  return clamp(int(floor((1.0 / depth_m - far_D) / step_D + 0.5)), 0, planes - 1);
}

// Disk kernels of radius r have area max(1, pi r^2) pixels: whole rings of equally distant taps
// (taps are ordered by distance) while they fit, and the ring that straddles the area with the
// fraction that is left. The area, and so the blur, grows continuously with r.
float disk_area(float radius) {
  return max(1.0, 3.14159265 * radius * radius);
}
