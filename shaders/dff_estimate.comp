#version 450
// Depth from focus, step 2, per pixel: the focus measure summed over a (2w+1)^2 window in each
// focal image (2w+1 row sums of dff_box_rows.comp); the sharpest image; its focus distance refined by a Gaussian through it and its
// neighbours (a parabola in log measure, vertex kept between the neighbours' distances); a
// confidence = (how far the peak stands above the weakest image) * (how far the texture
// stands above the noise floor); and the colour of the sharpest image, the fill's guide.
layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, r32f) uniform readonly image2D row_sums;
layout(set = 0, binding = 1, rgba32f) uniform readonly image2D captured;
layout(set = 0, binding = 2, rgba32f) uniform writeonly image2D estimate;  // D, confidence
layout(set = 0, binding = 3, rgba32f) uniform writeonly image2D guide;
layout(std430, set = 0, binding = 4) readonly buffer Focus { float focus_D[]; };
layout(push_constant) uniform Params {
  ivec2 size;
  int images;
  int window;         // w: the window is (2w+1)^2 pixels
  float noise_floor;  // summed measure of an untextured window
} pc;

const int max_images = 64;

void main() {
  ivec2 p = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(p, pc.size))) return;
  float fm[max_images];
  int best = 0;
  float lowest = 3.4e38;
  for (int i = 0; i < pc.images; ++i) {
    float sum = 0.0;
    for (int dy = -pc.window; dy <= pc.window; ++dy) {
      int y = clamp(p.y + dy, 0, pc.size.y - 1);
      sum += imageLoad(row_sums, ivec2(p.x, y + i * pc.size.y)).r;
    }
    fm[i] = sum;
    if (sum > fm[best]) best = i;
    lowest = min(lowest, sum);
  }
  float peak = fm[best];
  float depth = focus_D[best];
  if (best > 0 && best < pc.images - 1) {
    float x0 = focus_D[best - 1], x1 = focus_D[best], x2 = focus_D[best + 1];
    float y0 = log(fm[best - 1] + 1e-12), y1 = log(peak + 1e-12), y2 = log(fm[best + 1] + 1e-12);
    float denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
    float a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
    float b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
    if (a < 0.0) depth = clamp(-b / (2.0 * a), min(x0, x2), max(x0, x2));
  }
  float contrast = peak > 0.0 ? 1.0 - lowest / peak : 0.0;
  float texture = peak / (peak + pc.noise_floor);
  imageStore(estimate, p, vec4(depth, contrast * texture, 0.0, 0.0));
  imageStore(guide, p, imageLoad(captured, p + ivec2(0, best * pc.size.y)));
}
