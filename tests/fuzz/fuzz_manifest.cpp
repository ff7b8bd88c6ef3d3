// A bundle's manifest.json, checked as `mrfs deploy` and `run --watch` check a bundle: in a
// folder that holds one file (scene.mrscene), so that the files it lists can exist.
#include <fstream>

#include "runtime/pipeline/bundle.h"
#include "tests/fuzz/fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto manifest = mrfs::fuzz::as_file(data, size, "manifest.json");
  static const bool scene_written = [&] {
    std::ofstream(manifest.parent_path() / "scene.mrscene") << "{}";
    return true;
  }();
  (void)scene_written;
  (void)mrfs::pipeline::verify_bundle(manifest.parent_path());
  return 0;
}
