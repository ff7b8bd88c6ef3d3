#include "engine/scene/components.h"

namespace mrfs::scene {
namespace {
core::TypeRegistry make_types() {
  using core::Range;
  core::TypeRegistry types;
  types.add<Name>("Name").field("value", &Name::value, "display name");
  types.add<Transform>("Transform")
      .field("parent", &Transform::parent, "parent entity; null for the world")
      .field("translation", &Transform::translation, "position in the parent frame, m",
             Range{-1e4, 1e4})
      .field("rotation", &Transform::rotation, "orientation as a unit quaternion", Range{-1.0, 1.0})
      .field("scale", &Transform::scale, "scale per axis", Range{-1e4, 1e4});
  types.add<Mesh>("Mesh")
      .asset_path("asset", &Mesh::asset, "glTF/GLB path relative to the scene, or builtin:<shape>",
                  core::AssetKind::model)
      .field("node", &Mesh::node, "glTF node whose mesh is drawn", Range{0, 1e6});
  types.add<Material>("Material")
      .field("base_color", &Material::base_color, "linear RGBA factor", Range{0.0, 1.0})
      .asset_path("base_color_texture", &Material::base_color_texture,
                  "image path relative to the scene; empty for none", core::AssetKind::image)
      .enumeration("alpha_mode", &Material::alpha_mode, "how alpha is used",
                   {"opaque", "mask", "blend"})
      .field("alpha_cutoff", &Material::alpha_cutoff, "mask threshold", Range{0.0, 1.0});
  types.add<VirtualContent>("VirtualContent")
      .field("visible", &VirtualContent::visible, "drawn when true");
  types.add<PhantomOccluder>("PhantomOccluder")
      .field("enabled", &PhantomOccluder::enabled, "writes depth when true");
  types.add<RigCamera>("RigCamera")
      .enumeration("eye", &RigCamera::eye, "which eye this camera serves", {"left", "right"})
      .field("fov_y_deg", &RigCamera::fov_y_deg, "vertical field of view, deg", Range{1, 170})
      .field("width_px", &RigCamera::width_px, "image width", Range{1, 16384})
      .field("height_px", &RigCamera::height_px, "image height", Range{1, 16384})
      .field("aperture_mm", &RigCamera::aperture_mm, "aperture diameter, mm", Range{0, 100})
      .field("near_m", &RigCamera::near_m, "near clip distance, m", Range{1e-4, 1e3})
      .field("far_m", &RigCamera::far_m, "far clip distance, m", Range{1e-3, 1e6});
  types.add<DisplayLayout>("DisplayLayout")
      .field("panels", &DisplayLayout::panels, "number of additive panels", Range{1, 3})
      .field("volume_D", &DisplayLayout::volume_D, "depth spanned by the panels, D", Range{0, 4})
      .field("center_D", &DisplayLayout::center_D, "volume centre before gaze moves it, D",
             Range{0, 10})
      .field("ftl_min_D", &DisplayLayout::ftl_min_D,
             "lowest volume centre the display FTL reaches, D", Range{0, 10})
      .field("ftl_max_D", &DisplayLayout::ftl_max_D, "upper bound of the volume centre, D",
             Range{0, 10})
      .field("panel_width_px", &DisplayLayout::panel_width_px, "panel width", Range{1, 16384})
      .field("panel_height_px", &DisplayLayout::panel_height_px, "panel height", Range{1, 16384})
      .field("fov_x_deg", &DisplayLayout::fov_x_deg, "horizontal field of view, deg", Range{1, 170})
      .field("fov_y_deg", &DisplayLayout::fov_y_deg, "vertical field of view, deg", Range{1, 170})
      .field("processing_width_px", &DisplayLayout::processing_width_px,
             "resolution the stack is processed at", Range{1, 16384})
      .field("processing_height_px", &DisplayLayout::processing_height_px,
             "resolution the stack is processed at", Range{1, 16384})
      .field("pupil_mm", &DisplayLayout::pupil_mm, "the eye's pupil diameter, mm", Range{0.5, 10})
      .field("stack_spacing_D", &DisplayLayout::stack_spacing_D,
             "focal images every this many diopters across the volume", Range{0.01, 1})
      .enumeration("solver", &DisplayLayout::solver, "how the stack is split onto the panels",
                   {"weighted_sart", "sart", "fourier"})
      .field("iterations", &DisplayLayout::iterations, "SART iterations (fourier: refinements)",
             Range{0, 10000})
      .field("weighted_iterations", &DisplayLayout::weighted_iterations,
             "how many of them use the focal-image weights; the rest are plain SART",
             Range{0, 10000});
  types.add<RealDepth>("RealDepth")
      .enumeration("source", &RealDepth::source, "where the real world's depth comes from",
                   {"phantom", "capture", "focus"})
      .enumeration("mix", &RealDepth::mix, "how rendered and captured focal stacks are mixed",
                   {"over", "phantom", "paper"})
      .field("min_confidence", &RealDepth::min_confidence,
             "focus: depth estimates below this confidence are filled from neighbours",
             Range{0.0, 1.0});
  types.add<Animation>("Animation")
      .field("amplitude_m", &Animation::amplitude_m, "peak offset of the oscillation, m")
      .field("period_s", &Animation::period_s, "oscillation period, s", Range{1e-3, 1e6})
      .field("phase_rad", &Animation::phase_rad, "oscillation phase at t = 0, rad")
      .field("spin_axis", &Animation::spin_axis, "axis of the rotation (parent frame)")
      .field("spin_deg_s", &Animation::spin_deg_s, "rotation speed, deg/s", Range{-1e5, 1e5});
  types.add<CaptureBackground>("CaptureBackground")
      .asset_path("capture", &CaptureBackground::capture, "capture folder relative to the scene",
                  core::AssetKind::capture)
      .field("frame", &CaptureBackground::frame, "frame index shown", Range{0, 1e9});
  types.add<FocalStackSettings>("FocalStackSettings")
      .enumeration("method", &FocalStackSettings::method, "how the focal stack is rendered",
                   {"five", "stereo", "ddc", "accum"})
      .enumeration("filter", &FocalStackSettings::filter, "CoC filtering of the MPI",
                   {"sorted", "naive", "spans"})
      .field("mpi_planes", &FocalStackSettings::mpi_planes, "MPI planes", Range{2, 256})
      .field("mpi_near_D", &FocalStackSettings::mpi_near_D, "nearest MPI plane, D",
             Range{0.01, 100})
      .field("mpi_far_D", &FocalStackSettings::mpi_far_D, "farthest MPI plane, D", Range{0, 100})
      .field("dilation_iterations", &FocalStackSettings::dilation_iterations,
             "edge dilation passes", Range{0, 64})
      .field("dilation_size", &FocalStackSettings::dilation_size, "edge dilation kernel width",
             Range{1, 31})
      .field("accum_grid", &FocalStackSettings::accum_grid,
             "accum: views per side of the aperture grid", Range{1, 255});
  return types;
}
}  // namespace

const core::TypeRegistry& component_types() {
  static const core::TypeRegistry types = make_types();
  return types;
}

}  // namespace mrfs::scene
